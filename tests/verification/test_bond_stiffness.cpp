/// \file
/// Stiffness of one parallel bond between two spheres, driven through a deck and the full
/// Simulation time loop. The expected values are the parallel-bond stiffnesses of Potyondy &
/// Cundall (2004, Int. J. Rock Mech. Min. Sci. 41, 1329) as the Altair EDEM help ("Bonding"
/// model) states them, computed here from the section properties:
///   axial k_n = S_n A, shear k_t = S_t A, twist k_tw = S_t J, bending k_b = S_n J/2,
///   A = pi R_B^2, J = pi R_B^4 / 2.
/// (a) One step with a prescribed relative velocity or spin must add exactly k * v * dt.
/// (b) A free degree of freedom oscillates with period 2 pi sqrt(m / k) (harmonic oscillator).
/// Values follow the paper's lower-skin bond (Table 1: S_n = 5.5e9 N/m^3, S_t = 5.5e8 N/m^3,
/// R_B = 1.1 mm) on 2 mm spheres; density 1000 kg/m^3 and E = 1e8 Pa are assumptions (the
/// Hertz part never acts: the centres are 4.4 mm apart, more than 2 r = 4 mm).

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/skin_bond_deck.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

namespace
{

using stalkdem::Simulation;
using stalkdem::Vec3;

constexpr double kPi = std::numbers::pi;
constexpr double kRadius = 2.0e-3;     // m, particle radius (paper)
constexpr double kDiskRadius = 1.1e-3; // m, bonded-disk radius R_B (paper)
constexpr double kSn = 5.5e9;          // N/m^3, normal stiffness per area (paper Table 1)
constexpr double kSt = 5.5e8;          // N/m^3, shear stiffness per area (paper Table 1)
constexpr double kDensity = 1000.0;    // kg/m^3, assumption
constexpr double kDistance = 4.4e-3;   // m, centre distance: bonded (< 2 * 2.5 mm), no contact

const double kArea = kPi * kDiskRadius * kDiskRadius;                   // A
const double kPolar = 0.5 * kPi * std::pow(kDiskRadius, 4);             // J
const double kMass = kDensity * 4.0 / 3.0 * kPi * std::pow(kRadius, 3); // sphere
const double kInertia = 0.4 * kMass * kRadius * kRadius;                // solid sphere

std::string vec(const Vec3& v)
{
    return fmt::format("[{:.17g}, {:.17g}, {:.17g}]", v.x(), v.y(), v.z());
}

/// Two bonded spheres: particle 1 at the origin (clamped in translation and rotation), particle
/// 2 at kDistance * dir; `motion2` is the TOML body of particle 2's [[motion]] table (empty:
/// free), `v2`/`w2` its initial velocity and spin.
std::string pairDeck(double dt, const Vec3& dir, const Vec3& v2, const Vec3& w2,
                     const std::string& motion2, bool moments_on_particles = true,
                     double bond_time = 0.0)
{
    std::string d = fmt::format(
        R"(
[simulation]
dt = {dt:.17g}
steps = 1

{tables}
[[particle]]
material = "skin"
radius = {r:.17g}
position = [0, 0, 0]

[[particle]]
material = "skin"
radius = {r:.17g}
position = {x2}
velocity = {v2}
angular_velocity = {w2}

[[motion]]
ids = [1]
fix = ["translation", "rotation"]
)",
        fmt::arg("dt", dt),
        fmt::arg("tables",
                 stalkdem::test::skinBondTables({.density = kDensity,
                                                 .bond_time = bond_time,
                                                 .normal_stiffness = kSn,
                                                 .shear_stiffness = kSt,
                                                 .disk_radius = kDiskRadius,
                                                 .moments_on_particles = moments_on_particles})),
        fmt::arg("r", kRadius), fmt::arg("x2", vec(kDistance * dir.normalized())),
        fmt::arg("v2", vec(v2)), fmt::arg("w2", vec(w2)));
    if (!motion2.empty())
        d += "\n[[motion]]\nids = [2]\n" + motion2 + "\n";
    return d;
}

Simulation makeSim(const std::string& text)
{
    return Simulation(stalkdem::deck::parseDeck(text, "test_bond_stiffness").setup);
}

/// A tilted bond axis (not a coordinate axis, so that component mix-ups show) and two unit
/// vectors perpendicular to it.
const Vec3 kAxis = Vec3(1.0, 2.0, -0.5).normalized();
const Vec3 kPerp1 = kAxis.cross(Vec3::UnitZ()).normalized();
const Vec3 kPerp2 = kAxis.cross(kPerp1);

// ---------------------------------------------------------------------------------------------
// (a) One step with a prescribed relative motion adds exactly k * v * dt.
// Tolerance 1e-12 relative: the increment is one product of doubles; only the round-off of
// the geometry (normal from positions, projections) enters.
// ---------------------------------------------------------------------------------------------

constexpr double kStepDt = 1e-7;    // s
constexpr double kRoundOff = 1e-12; // relative

TEST(BondStiffnessOneStep, AxialIncrementIsSnAVdt)
{
    const double v = 0.01; // m/s along the axis
    Simulation sim =
        makeSim(pairDeck(kStepDt, kAxis, v * kAxis, Vec3::Zero(),
                         "velocity = " + vec(v * kAxis) + "\nangular_velocity = [0, 0, 0]"));
    ASSERT_EQ(sim.bonds().size(), 1u);
    EXPECT_EQ(sim.bonds().normal_force[0].norm(), 0.0) << "a bond starts stress-free";
    sim.step();
    const auto& b = sim.bonds();
    const Vec3 expected = kSn * kArea * v * kStepDt * kAxis; // force on a, toward b (tension)
    EXPECT_LT((b.normal_force[0] - expected).norm(), kRoundOff * expected.norm());
    EXPECT_LT(b.shear_force[0].norm(), kRoundOff * expected.norm());
    // The particles feel the bond force: +F on a (particle 1), -F on b.
    EXPECT_LT((sim.particles().force[0] - expected).norm(), kRoundOff * expected.norm());
    EXPECT_LT((sim.particles().force[1] + expected).norm(), kRoundOff * expected.norm());
    // Second step: the increment adds again (linear spring in the displacement).
    sim.step();
    EXPECT_LT((sim.bonds().normal_force[0] - 2.0 * expected).norm(), kRoundOff * expected.norm());
}

/// A bond formed during the run ([bonding] time > 0) starts stress-free at the positions of
/// its formation step; the next step adds the first increment (EDEM help: "after bonding, the
/// forces/torques ... are set to zero and are adjusted incrementally every time step").
TEST(BondStiffnessOneStep, BondFormedLaterStartsStressFree)
{
    const double v = 0.01;
    Simulation sim = makeSim(pairDeck(
        kStepDt, kAxis, v * kAxis, Vec3::Zero(),
        "velocity = " + vec(v * kAxis) + "\nangular_velocity = [0, 0, 0]", true, 2.5 * kStepDt));
    EXPECT_EQ(sim.bonds().size(), 0u);
    sim.step();
    sim.step();
    EXPECT_EQ(sim.bonds().size(), 0u) << "no bond before the bonding time";
    sim.step(); // t = 3 dt >= 2.5 dt: the bond forms here
    ASSERT_EQ(sim.bonds().size(), 1u);
    EXPECT_EQ(sim.bonds().normal_force[0].norm(), 0.0);
    EXPECT_EQ(sim.particles().force[1].norm(), 0.0);
    sim.step();
    const Vec3 expected = kSn * kArea * v * kStepDt * kAxis;
    EXPECT_LT((sim.bonds().normal_force[0] - expected).norm(), kRoundOff * expected.norm());
}

TEST(BondStiffnessOneStep, ShearIncrementIsStAVdt)
{
    const double v = 0.01; // m/s perpendicular to the axis
    Simulation sim =
        makeSim(pairDeck(kStepDt, kAxis, v * kPerp1, Vec3::Zero(),
                         "velocity = " + vec(v * kPerp1) + "\nangular_velocity = [0, 0, 0]"));
    sim.step();
    const auto& p = sim.particles();
    // The bond splits the relative velocity along the normal *after* the drift; compute that
    // normal independently from the positions.
    const Vec3 n = (p.position[1] - p.position[0]).normalized();
    const Vec3 vel = v * kPerp1;
    const Vec3 vt = vel - vel.dot(n) * n;
    const Vec3 shear = kSt * kArea * kStepDt * vt;
    const Vec3 normal = kSn * kArea * kStepDt * vel.dot(n) * n; // O(v dt / d) of the shear
    const double scale = kSt * kArea * v * kStepDt;
    EXPECT_LT((sim.bonds().shear_force[0] - shear).norm(), kRoundOff * scale);
    EXPECT_LT((sim.bonds().normal_force[0] - normal).norm(), kRoundOff * scale);
    // Shear force at the contact point (arm_b = d/2 for equal spheres) twists both particles:
    // torque on b = arm_b n x F_shear(on a) (particle 2's rotation is prescribed, but the
    // accumulated torque is still reported).
    const double arm = 0.5 * (p.position[1] - p.position[0]).norm();
    const Vec3 torque_b = arm * n.cross(shear);
    EXPECT_LT((p.torque[1] - torque_b).norm(), kRoundOff * scale * arm);
    EXPECT_LT((p.torque[0] - torque_b).norm(), kRoundOff * scale * arm); // arm_a = arm_b
}

TEST(BondStiffnessOneStep, TwistIncrementIsStJWdt)
{
    const double w = 3.0; // rad/s about the bond axis
    Simulation sim =
        makeSim(pairDeck(kStepDt, kAxis, Vec3::Zero(), w * kAxis,
                         "velocity = [0, 0, 0]\nangular_velocity = " + vec(w * kAxis)));
    sim.step();
    const Vec3 expected = kSt * kPolar * w * kStepDt * kAxis; // moment on a
    EXPECT_LT((sim.bonds().twist_moment[0] - expected).norm(), kRoundOff * expected.norm());
    EXPECT_LT(sim.bonds().bend_moment[0].norm(), kRoundOff * expected.norm());
    EXPECT_LT(sim.bonds().shear_force[0].norm() * kDistance, kRoundOff * expected.norm());
    EXPECT_LT((sim.particles().torque[0] - expected).norm(), kRoundOff * expected.norm());
    EXPECT_LT((sim.particles().torque[1] + expected).norm(), kRoundOff * expected.norm());
}

/// Spin of b about an axis perpendicular to the bond: bending moment S_n (J/2) w dt, plus the
/// shear spring at the contact point, which moves by -arm_b w x n.
void checkBendingStep(bool moments_on_particles)
{
    const double w = 3.0; // rad/s about kPerp2
    Simulation sim = makeSim(pairDeck(kStepDt, kAxis, Vec3::Zero(), w * kPerp2,
                                      "velocity = [0, 0, 0]\nangular_velocity = " + vec(w * kPerp2),
                                      moments_on_particles));
    sim.step();
    const double arm_b = 0.5 * kDistance;
    const Vec3 bend = kSn * 0.5 * kPolar * w * kStepDt * kPerp2;
    const Vec3 shear = kSt * kArea * kStepDt * (-arm_b * (w * kPerp2).cross(kAxis));
    EXPECT_LT((sim.bonds().bend_moment[0] - bend).norm(), kRoundOff * bend.norm());
    EXPECT_LT((sim.bonds().shear_force[0] - shear).norm(), kRoundOff * shear.norm());
    EXPECT_LT(sim.bonds().twist_moment[0].norm(), kRoundOff * bend.norm());
    // Torque on b: the shear couple arm_b n x F_shear = -S_t A arm_b^2 w dt (along the spin)
    // minus the bending moment when moments act on the particles.
    const Vec3 couple = -kSt * kArea * arm_b * arm_b * w * kStepDt * kPerp2;
    const Vec3 torque_b = couple - (moments_on_particles ? bend : Vec3::Zero());
    EXPECT_LT((sim.particles().torque[1] - torque_b).norm(), kRoundOff * torque_b.norm());
}

TEST(BondStiffnessOneStep, BendingIncrementIsSnHalfJWdt)
{
    checkBendingStep(true);
}
TEST(BondStiffnessOneStep, BendingMomentNotAppliedWhenSwitchedOff)
{
    checkBendingStep(false);
}

// ---------------------------------------------------------------------------------------------
// (b) Oscillation periods. Particle 1 is clamped; particle 2 moves in one degree of freedom
// (the others are clamped or not excited) from an initial velocity. The period is measured
// from the zero crossings of that velocity (linear interpolation between steps) over five
// periods and compared with 2 pi sqrt(m / k). Tolerance 0.5 %: velocity Verlet's period error
// is (w dt)^2 / 24 = 4e-5 at dt = T / 200, the crossing interpolation error is smaller still.
// ---------------------------------------------------------------------------------------------

/// Steps the simulation for `periods` expected periods and returns the measured period from
/// the zero crossings of component `sample(sim)`.
template <class Sample>
double measurePeriod(Simulation& sim, double period_expected, int periods, Sample sample)
{
    const int steps = static_cast<int>(std::ceil(periods * period_expected / sim.dt()));
    std::vector<double> crossings;
    double prev = sample(sim), t_prev = sim.time();
    for (int s = 0; s < steps; ++s)
    {
        sim.step();
        const double cur = sample(sim);
        if ((prev > 0.0) != (cur > 0.0) && prev != cur)
            crossings.push_back(t_prev + (sim.time() - t_prev) * prev / (prev - cur));
        prev = cur;
        t_prev = sim.time();
    }
    EXPECT_GE(crossings.size(), 4u) << "no oscillation";
    if (crossings.size() < 2)
        return 0.0;
    return 2.0 * (crossings.back() - crossings.front()) / double(crossings.size() - 1);
}

constexpr double kPeriodTol = 5e-3; // relative, see above

/// Velocity Verlet integrates x'' = -w^2 x with the discrete frequency w_d given by
/// sin(w_d dt / 2) = w dt / 2 (standard leap-frog dispersion relation), so the period it
/// produces is 2 pi / w_d. The measured period must match that to 1e-6 (interpolation of the
/// crossings): this shows the bond is exactly the linear spring k, with no extra stiffness.
constexpr double kDiscreteTol = 1e-6; // relative

void checkPeriod(const char* what, double period, double measured, double dt)
{
    const double w = 2.0 * kPi / period;
    const double period_verlet = 2.0 * kPi / (2.0 / dt * std::asin(0.5 * w * dt));
    std::printf("%s period: expected %.6e s (Verlet %.6e s), measured %.6e s (rel %.2e, "
                "vs Verlet %.2e)\n",
                what, period, period_verlet, measured, measured / period - 1.0,
                measured / period_verlet - 1.0);
    EXPECT_NEAR(measured / period, 1.0, kPeriodTol) << what;
    EXPECT_NEAR(measured / period_verlet, 1.0, kDiscreteTol) << what;
}

TEST(BondStiffnessPeriod, Axial)
{
    const double k = kSn * kArea;
    const double period = 2.0 * kPi * std::sqrt(kMass / k);
    const double v0 = 1e-3; // m/s: amplitude v0 / w = 4e-8 m, far below the 0.4 mm gap
    Simulation sim = makeSim(pairDeck(period / 200.0, Vec3::UnitX(), v0 * Vec3::UnitX(),
                                      Vec3::Zero(), "fix = [\"rotation\"]"));
    const double measured = measurePeriod(
        sim, period, 5, [](const Simulation& s) { return s.particles().velocity[1].x(); });
    checkPeriod("axial", period, measured, sim.dt());
}

TEST(BondStiffnessPeriod, Shear)
{
    const double k = kSt * kArea;
    const double period = 2.0 * kPi * std::sqrt(kMass / k);
    const double v0 = 1e-3; // m/s: amplitude 1.3e-7 m; the axis tilts by 3e-5 rad at most
    Simulation sim = makeSim(pairDeck(period / 200.0, Vec3::UnitX(), v0 * Vec3::UnitY(),
                                      Vec3::Zero(), "fix = [\"rotation\"]"));
    const double measured = measurePeriod(
        sim, period, 5, [](const Simulation& s) { return s.particles().velocity[1].y(); });
    checkPeriod("shear", period, measured, sim.dt());
}

TEST(BondStiffnessPeriod, Twist)
{
    const double k = kSt * kPolar;
    const double period = 2.0 * kPi * std::sqrt(kInertia / k);
    Simulation sim = makeSim(pairDeck(period / 200.0, Vec3::UnitX(), Vec3::Zero(),
                                      0.1 * Vec3::UnitX(), "fix = [\"translation\"]"));
    const double measured = measurePeriod(
        sim, period, 5, [](const Simulation& s) { return s.particles().angular_velocity[1].x(); });
    checkPeriod("twist", period, measured, sim.dt());
}

/// Rotation of particle 2 about z with its translation clamped: the bending spring S_n J/2
/// (only when moments act on the particles) plus the shear spring at the contact point, whose
/// couple gives S_t A arm_b^2 with arm_b = d r_b / (r_a + r_b).
void checkBendingPeriod(bool moments_on_particles)
{
    const double arm_b = kDistance * kRadius / (kRadius + kRadius);
    const double k =
        (moments_on_particles ? kSn * 0.5 * kPolar : 0.0) + kSt * kArea * arm_b * arm_b;
    const double period = 2.0 * kPi * std::sqrt(kInertia / k);
    Simulation sim =
        makeSim(pairDeck(period / 200.0, Vec3::UnitX(), Vec3::Zero(), 0.1 * Vec3::UnitZ(),
                         "fix = [\"translation\"]", moments_on_particles));
    const double measured = measurePeriod(
        sim, period, 5, [](const Simulation& s) { return s.particles().angular_velocity[1].z(); });
    checkPeriod(moments_on_particles ? "bending (moments on particles)"
                                     : "bending (shear couple only)",
                period, measured, sim.dt());
}

TEST(BondStiffnessPeriod, BendingWithMoments)
{
    checkBendingPeriod(true);
}
TEST(BondStiffnessPeriod, BendingShearCoupleOnly)
{
    checkBendingPeriod(false);
}

/// The bundled deck runs/verification/bonds/two_particle_axial.toml, run as its README says:
/// the numbers the README quotes (period, force amplitude) must hold.
TEST(BondStiffnessPeriod, BundledAxialDeck)
{
    const auto deck = stalkdem::deck::loadDeck(std::string(STALKDEM_SOURCE_DIR) +
                                               "/runs/verification/bonds/two_particle_axial.toml");
    Simulation sim(deck.setup);
    const double k = kSn * kArea;
    const double period = 2.0 * kPi * std::sqrt(kMass / k); // 2.5155e-4 s
    const double v0 = 1e-3;                                 // m/s, the deck's initial velocity
    ASSERT_EQ(deck.run.steps, 1000);
    double f_max = 0;
    std::vector<double> crossings;
    double prev = sim.particles().velocity[1].x();
    for (std::int64_t s = 0; s < deck.run.steps; ++s)
    {
        const double t_prev = sim.time();
        sim.step();
        const double cur = sim.particles().velocity[1].x();
        if ((prev > 0.0) != (cur > 0.0))
            crossings.push_back(t_prev + sim.dt() * prev / (prev - cur));
        prev = cur;
        f_max = std::max(f_max, std::abs(sim.bonds().normal_force[0].x()));
    }
    ASSERT_GE(crossings.size(), 9u);
    const double measured =
        2.0 * (crossings.back() - crossings.front()) / double(crossings.size() - 1);
    checkPeriod("bundled deck axial", period, measured, sim.dt());
    // Force amplitude v0 sqrt(k m) = 8.370e-4 N. Velocity Verlet's amplitude exceeds v0 / w by
    // ~(w dt)^2 / 8 = 1.2e-4 and sampling once per step misses the peak by < 1.2e-4: 1e-3.
    std::printf("bundled deck: max |F_n| %.6e N (v0 sqrt(k m) = %.6e N)\n", f_max,
                v0 * std::sqrt(k * kMass));
    EXPECT_NEAR(f_max / (v0 * std::sqrt(k * kMass)), 1.0, 1e-3);
}

} // namespace
