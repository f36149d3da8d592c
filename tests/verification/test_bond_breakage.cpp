/// \file
/// Breakage of one parallel bond between two spheres under prescribed ramps, through a deck
/// and the full Simulation. Break criteria (Potyondy & Cundall 2004, Int. J. Rock Mech. Min.
/// Sci. 41, 1329; Altair EDEM help, "Bonding" model):
///   sigma_max = F_n / A + |M_t| R_B / I > sigma_c,   tau_max = |F_t| / A + |M_n| R_B / J > tau_c,
///   A = pi R_B^2, J = pi R_B^4 / 2, I = J / 2,
/// with the normal force signed (tension > 0, "signed") or, as in the public EDEM API example
/// CBonded.cpp, sigma = -|F_n| / A + |M_t| R_B / I tested as |sigma| > sigma_c ("magnitude").
/// A bond also ends (kSeparation) once the centre distance exceeds the sum of the
/// after-bonding contact radii. Bond values are the paper's Table 1 lower skin (S_n = 5.5e9,
/// S_t = 5.5e8 N/m^3, sigma_c = 1.4182e8 Pa, tau_c = 1.243e7 Pa, R_B = 1.1 mm) where they are
/// reachable; where a ramp would need more than the gap between the spheres, a lower strength
/// is used and the comment says so. Density 1000 kg/m^3 and E = 1e8 Pa are assumptions; the
/// spheres (r = 2 mm) start 4.4 mm apart, so the Hertz contact never acts.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/skin_bond_deck.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>

namespace
{

using stalkdem::BondBreakEvent;
using stalkdem::BondBreakMode;
using stalkdem::Simulation;
using stalkdem::Vec3;

constexpr double kPi = std::numbers::pi;
constexpr double kRadius = 2.0e-3;       // m (paper)
constexpr double kDiskRadius = 1.1e-3;   // m, R_B (paper)
constexpr double kSn = 5.5e9;            // N/m^3 (paper Table 1)
constexpr double kSt = 5.5e8;            // N/m^3 (paper Table 1)
constexpr double kSigmaPaper = 1.4182e8; // Pa (paper Table 1)
constexpr double kTauPaper = 1.243e7;    // Pa (paper Table 1)
constexpr double kDistance = 4.4e-3;     // m, initial centre distance
constexpr double kHuge = 1e30;           // Pa, "unbreakable"

const double kArea = kPi * kDiskRadius * kDiskRadius;
const double kPolar = 0.5 * kPi * std::pow(kDiskRadius, 4);
const double kBendInertia = 0.5 * kPolar;

/// A tilted bond axis and a unit vector perpendicular to it.
const Vec3 kAxis = Vec3(1.0, 2.0, -0.5).normalized();
const Vec3 kPerp = kAxis.cross(Vec3::UnitZ()).normalized();

std::string vec(const Vec3& v)
{
    return fmt::format("[{:.17g}, {:.17g}, {:.17g}]", v.x(), v.y(), v.z());
}

struct PairCase
{
    double dt = 1e-7;
    double sigma_c = kSigmaPaper, tau_c = kTauPaper;
    double contact_radius_after = 5e-3; // m; the bond ends beyond twice this distance
    std::string breakage = "signed";
    bool rotate_with_pair = true;
    Vec3 axis = kAxis;
    Vec3 v1 = Vec3::Zero(), w1 = Vec3::Zero(); // prescribed motion of particle 1
    Vec3 v2 = Vec3::Zero(), w2 = Vec3::Zero(); // prescribed motion of particle 2
};

/// Two bonded spheres, both with prescribed translation and rotation.
Simulation makePair(const PairCase& c)
{
    const std::string text = fmt::format(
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

[[motion]]
ids = [1]
velocity = {v1}
angular_velocity = {w1}

[[motion]]
ids = [2]
velocity = {v2}
angular_velocity = {w2}
)",
        fmt::arg("dt", c.dt),
        fmt::arg("tables",
                 stalkdem::test::skinBondTables({.contact_radius_after = c.contact_radius_after,
                                                 .normal_stiffness = kSn,
                                                 .shear_stiffness = kSt,
                                                 .sigma_c = c.sigma_c,
                                                 .tau_c = c.tau_c,
                                                 .disk_radius = kDiskRadius,
                                                 .breakage = c.breakage,
                                                 .rotate_with_pair = c.rotate_with_pair})),
        fmt::arg("r", kRadius), fmt::arg("x2", vec(kDistance * c.axis)), fmt::arg("v1", vec(c.v1)),
        fmt::arg("w1", vec(c.w1)), fmt::arg("v2", vec(c.v2)), fmt::arg("w2", vec(c.w2)));
    return Simulation(stalkdem::deck::parseDeck(text, "test_bond_breakage").setup);
}

struct Break
{
    BondBreakEvent event;
    std::int64_t step;
    double distance; ///< m, centre distance at the breaking step
};

/// Steps until the bond breaks (or max_steps); at most one event may appear.
std::optional<Break> runUntilBreak(Simulation& sim, std::int64_t max_steps)
{
    for (std::int64_t s = 0; s < max_steps; ++s)
    {
        sim.step();
        auto events = sim.takeBreakEvents();
        if (events.empty())
            continue;
        EXPECT_EQ(events.size(), 1u);
        const auto& p = sim.particles();
        return Break{events.front(), sim.stepCount(), (p.position[1] - p.position[0]).norm()};
    }
    return std::nullopt;
}

/// Bonds break within one step's increment of the critical value: the stress at the event is
/// in [critical, critical + increment]. A small relative slack (1e-9) covers the round-off of
/// summing ~1e4 increments.
void expectWithinOneIncrement(double value, double critical, double increment, const char* what)
{
    EXPECT_GT(value, critical * (1.0 - 1e-12)) << what;
    EXPECT_LE(value, critical + increment * (1.0 + 1e-6) + 1e-9 * critical) << what;
}

// ---------------------------------------------------------------------------------------------
// Tensile ramp with the paper's strength. sigma_c / S_n = 25.8 mm of stretch is needed, far
// beyond the paper's after-bonding contact radius (6 mm, 12 mm reach), so pure tension never
// breaks a paper bond by stress; contact_radius_after = 20 mm keeps separation out of the way.
// ---------------------------------------------------------------------------------------------

TEST(BondBreakage, TensileRampBreaksAtCriticalNormalStress)
{
    PairCase c;
    c.dt = 1e-6;
    c.contact_radius_after = 20e-3;
    const double v = 1.0; // m/s along the axis: stress increment S_n v dt = 5.5 kPa per step
    c.v2 = v * kAxis;
    Simulation sim = makePair(c);
    const double increment = kSn * v * c.dt;
    // First step with k S_n v dt > sigma_c.
    const auto expected_step = static_cast<std::int64_t>(std::floor(kSigmaPaper / increment)) + 1;
    const auto br = runUntilBreak(sim, expected_step + 10);
    ASSERT_TRUE(br.has_value()) << "the bond did not break";
    std::printf("tensile: break at step %lld (expected %lld), sigma %.8e Pa (sigma_c %.8e, "
                "increment %.3e), stretch %.6e m\n",
                (long long)br->step, (long long)expected_step, br->event.sigma_max, kSigmaPaper,
                increment, br->distance - kDistance);
    EXPECT_EQ(br->event.mode, BondBreakMode::kTensile);
    EXPECT_EQ(br->step, expected_step);
    EXPECT_NEAR(br->event.time, double(expected_step) * c.dt, 1e-9 * c.dt * double(expected_step));
    expectWithinOneIncrement(br->event.sigma_max, kSigmaPaper, increment, "sigma at break");
    // sigma = k S_n v dt exactly (1e-9: round-off of the summed increments).
    EXPECT_NEAR(br->event.sigma_max / (double(expected_step) * increment), 1.0, 1e-9);
    EXPECT_LT(br->event.tau_max, 1e-9 * kTauPaper) << "pure tension makes no shear";
    EXPECT_NEAR(br->distance - kDistance, double(expected_step) * v * c.dt, 1e-9);
    // The event's position is the midpoint of the two centres.
    const auto& p = sim.particles();
    EXPECT_LT((br->event.position - 0.5 * (p.position[0] + p.position[1])).norm(), 1e-15);
    EXPECT_EQ(br->event.a, 1u);
    EXPECT_EQ(br->event.b, 2u);
    // The bond is gone: state recorded, no elastic energy; its energy sigma^2 A / (2 S_n)
    // (= F^2 / (2 k) with F = sigma A, k = S_n A) went to the dissipated tally.
    EXPECT_EQ(sim.bonds().state[0], BondBreakMode::kTensile);
    EXPECT_EQ(sim.brokenBonds(), 1u);
    const auto e = sim.energies();
    EXPECT_EQ(e.bond_elastic, 0.0);
    const double fracture = br->event.sigma_max * br->event.sigma_max * kArea / (2.0 * kSn);
    EXPECT_NEAR(e.dissipated / fracture, 1.0, 1e-9);
    sim.step();
    EXPECT_EQ(sim.particles().force[1].norm(), 0.0) << "a broken bond must not act";
    EXPECT_TRUE(sim.takeBreakEvents().empty()) << "a bond breaks once";
}

/// The bundled deck runs/verification/bonds/tensile_ramp.toml (the same ramp along x), run for
/// its full length: the README's numbers (break step 25786, sigma 1.41823e8 Pa) must hold.
TEST(BondBreakage, BundledTensileRampDeck)
{
    const auto deck = stalkdem::deck::loadDeck(std::string(STALKDEM_SOURCE_DIR) +
                                               "/runs/verification/bonds/tensile_ramp.toml");
    Simulation sim(deck.setup);
    const double increment = kSn * 1.0 * deck.setup.dt; // v = 1 m/s in the deck
    const auto expected_step = static_cast<std::int64_t>(std::floor(kSigmaPaper / increment)) + 1;
    ASSERT_EQ(expected_step, 25786);
    const auto br = runUntilBreak(sim, deck.run.steps);
    ASSERT_TRUE(br.has_value());
    EXPECT_EQ(br->event.mode, BondBreakMode::kTensile);
    EXPECT_EQ(br->step, expected_step);
    EXPECT_NEAR(br->event.sigma_max / 1.41823e8, 1.0, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Shear, pure: twisting particle 2 about the bond axis gives tau_max = |M_n| R_B / J =
// S_t R_B theta with nothing else changing (no geometry change), so the paper's tau_c is
// reachable (theta_c = tau_c / (S_t R_B) = 20.5 rad).
// ---------------------------------------------------------------------------------------------

TEST(BondBreakage, TwistRampBreaksInShearAtCriticalShearStress)
{
    PairCase c;
    c.dt = 1e-6;
    const double w = 1000.0; // rad/s: tau increment S_t R_B w dt = 605 Pa per step
    c.w2 = w * kAxis;
    Simulation sim = makePair(c);
    const double increment = kSt * kDiskRadius * w * c.dt;
    const auto expected_step = static_cast<std::int64_t>(std::floor(kTauPaper / increment)) + 1;
    const auto br = runUntilBreak(sim, expected_step + 10);
    ASSERT_TRUE(br.has_value());
    std::printf("twist: break at step %lld (expected %lld), tau %.8e Pa (tau_c %.8e)\n",
                (long long)br->step, (long long)expected_step, br->event.tau_max, kTauPaper);
    EXPECT_EQ(br->event.mode, BondBreakMode::kShear);
    EXPECT_EQ(br->step, expected_step);
    expectWithinOneIncrement(br->event.tau_max, kTauPaper, increment, "tau at break");
    EXPECT_LT(std::abs(br->event.sigma_max), 1e-9 * kSigmaPaper);
    EXPECT_EQ(sim.bonds().state[0], BondBreakMode::kShear);
}

// ---------------------------------------------------------------------------------------------
// Shear by translation: particle 2 moves perpendicular to the axis (both spins clamped). The
// stored shear force co-rotates with the pair and grows by S_t A v cos(theta) dt, theta the
// tilt of the axis, so |F_t| = S_t A d asinh(y / d) and the bond breaks at
//   y_c = d sinh(tau_c / (S_t d))   (not the small-strain tau_c / S_t).
// The paper's tau_c needs y_c = 0.37 m (tension breaks first), so tau_c = 1e6 Pa here: then
// y_c = 1.87 mm, 1.2 % more than tau_c / S_t = 1.82 mm, and sigma stays ~2e6 Pa << sigma_c.
// ---------------------------------------------------------------------------------------------

TEST(BondBreakage, ShearRampBreaksInShearAtCriticalShearStress)
{
    PairCase c;
    c.dt = 1e-7;
    c.tau_c = 1e6;
    const double v = 1.0; // m/s perpendicular to the axis
    c.v2 = v * kPerp;
    Simulation sim = makePair(c);
    const double increment = kSt * v * c.dt; // upper bound of the tau increment per step
    const double y_c = kDistance * std::sinh(c.tau_c / (kSt * kDistance));
    const auto br = runUntilBreak(sim, static_cast<std::int64_t>(2.0 * y_c / (v * c.dt)));
    ASSERT_TRUE(br.has_value());
    const double y = double(br->step) * v * c.dt;
    std::printf("shear: break at y = %.6e m (d sinh(tau_c/(S_t d)) = %.6e, tau_c/S_t = %.6e), "
                "tau %.8e Pa, sigma %.4e Pa\n",
                y, y_c, c.tau_c / kSt, br->event.tau_max, br->event.sigma_max);
    EXPECT_EQ(br->event.mode, BondBreakMode::kShear);
    expectWithinOneIncrement(br->event.tau_max, c.tau_c, increment, "tau at break");
    // 1e-4 relative: one step is 5e-5 of y_c; the Riemann sum of cos(theta) adds less.
    EXPECT_NEAR(y / y_c, 1.0, 1e-4);
    EXPECT_GT(y / (c.tau_c / kSt) - 1.0, 0.01) << "the co-rotated shear must follow asinh";
    // The normal part integrates v sin(theta) dt = the distance change: sigma = S_n (d' - d).
    const double sigma_geo = kSn * (std::hypot(kDistance, y) - kDistance);
    EXPECT_NEAR(br->event.sigma_max / sigma_geo, 1.0, 1e-3);
}

// ---------------------------------------------------------------------------------------------
// Separation: an unbreakable bond ends once d > 2 * contact_radius_after (here 2 * 2.5 mm).
// ---------------------------------------------------------------------------------------------

TEST(BondBreakage, SeparationEndsBondBeyondContactRadiusAfter)
{
    PairCase c;
    c.dt = 1e-7;
    c.sigma_c = c.tau_c = kHuge;
    c.contact_radius_after = 2.5e-3;
    const double v = 1.0;
    c.v2 = v * kAxis;
    Simulation sim = makePair(c);
    const double reach = 2.0 * c.contact_radius_after;
    const auto br =
        runUntilBreak(sim, static_cast<std::int64_t>(2.0 * (reach - kDistance) / (v * c.dt)));
    ASSERT_TRUE(br.has_value());
    std::printf("separation: at d = %.9e m (limit %.9e m, step %.1e m)\n", br->distance, reach,
                v * c.dt);
    EXPECT_EQ(br->event.mode, BondBreakMode::kSeparation);
    EXPECT_GT(br->distance, reach);
    EXPECT_LE(br->distance, reach + v * c.dt * (1.0 + 1e-6));
    EXPECT_EQ(sim.bonds().state[0], BondBreakMode::kSeparation);
}

// ---------------------------------------------------------------------------------------------
// Pure compression, signed vs magnitude. The paper's sigma_c needs 25.8 mm of compression,
// more than the 0.4 mm gap before the spheres touch, so sigma_c = 1e6 Pa (0.18 mm) here; the
// ramp runs to 2 sigma_c (0.36 mm, still no contact).
//   signed (Potyondy & Cundall): sigma = F_n / A < 0, never a tensile break.
//   magnitude (EDEM API example): |sigma| = |F_n| / A > sigma_c breaks (mode kTensile, the
//   normal-stress mode), with sigma_max = -|F_n| / A at the event.
// ---------------------------------------------------------------------------------------------

PairCase compressionCase(const std::string& breakage)
{
    PairCase c;
    c.dt = 1e-7;
    c.sigma_c = 1e6;
    c.breakage = breakage;
    c.v2 = -0.1 * kAxis; // approach at 0.1 m/s: 55 Pa per step
    return c;
}

TEST(BondBreakage, SignedCompressionNeverBreaks)
{
    const PairCase c = compressionCase("signed");
    Simulation sim = makePair(c);
    const double increment = kSn * 0.1 * c.dt;
    const auto steps = static_cast<std::int64_t>(2.0 * c.sigma_c / increment);
    EXPECT_FALSE(runUntilBreak(sim, steps).has_value());
    EXPECT_EQ(sim.bonds().state[0], BondBreakMode::kIntact);
    EXPECT_EQ(sim.activeContacts(), 0u) << "the spheres must not touch in this test";
    // sigma_max is signed: -k S_n v dt (1e-9 for round-off).
    EXPECT_NEAR(sim.bonds().sigma_max[0] / (-double(steps) * increment), 1.0, 1e-9);
    std::printf("signed compression: intact at sigma = %.6e Pa = %.3f sigma_c\n",
                sim.bonds().sigma_max[0], sim.bonds().sigma_max[0] / c.sigma_c);
}

TEST(BondBreakage, MagnitudeCompressionBreaksAtCriticalStress)
{
    const PairCase c = compressionCase("magnitude");
    Simulation sim = makePair(c);
    const double increment = kSn * 0.1 * c.dt;
    const auto expected_step = static_cast<std::int64_t>(std::floor(c.sigma_c / increment)) + 1;
    const auto br = runUntilBreak(sim, 2 * expected_step);
    ASSERT_TRUE(br.has_value());
    std::printf("magnitude compression: break at step %lld (expected %lld), sigma %.8e Pa\n",
                (long long)br->step, (long long)expected_step, br->event.sigma_max);
    EXPECT_EQ(br->event.mode, BondBreakMode::kTensile);
    EXPECT_EQ(br->step, expected_step);
    expectWithinOneIncrement(-br->event.sigma_max, c.sigma_c, increment, "|sigma| at break");
}

// ---------------------------------------------------------------------------------------------
// Tension plus bending. Particle 2 moves out along the axis at v while the two spheres spin in
// opposite senses about kPerp at w = v / R_B (equal arms: the contact point does not slide,
// so there is no shear force; relative spin 2w). Per step: axial stress S_n v dt, bending
// stress |M_t| R_B / I = S_n R_B (2 w) dt = 2 S_n v dt.
//   signed:    sigma = 3 S_n v t   -> breaks at t_s = sigma_c / (3 S_n v)
//   magnitude: sigma = -S_n v t + 2 S_n v t = S_n v t -> breaks 3x later (partial cancelling)
// sigma_c = 1e6 Pa (the paper's value would need 8.6 mm of stretch and 16 rad).
// ---------------------------------------------------------------------------------------------

std::optional<Break> tensionBending(const std::string& breakage, double& increment)
{
    PairCase c;
    c.dt = 1e-7;
    c.sigma_c = 1e6;
    c.tau_c = kHuge;
    c.breakage = breakage;
    const double v = 0.1, w = v / kDiskRadius;
    c.v2 = v * kAxis;
    c.w1 = -w * kPerp;
    c.w2 = w * kPerp;
    Simulation sim = makePair(c);
    increment = kSn * v * c.dt;
    auto br = runUntilBreak(sim, static_cast<std::int64_t>(2.0 * c.sigma_c / increment));
    if (br)
    {
        EXPECT_LT(br->event.tau_max, 1e-9 * c.sigma_c) << "pure bending makes no shear";
    }
    return br;
}

TEST(BondBreakage, TensionPlusBendingSignedAddsMagnitudeCancels)
{
    const double sigma_c = 1e6;
    double inc = 0;
    const auto s = tensionBending("signed", inc);
    const auto m = tensionBending("magnitude", inc);
    ASSERT_TRUE(s.has_value());
    ASSERT_TRUE(m.has_value());
    std::printf("tension+bending: signed breaks at step %lld (sigma %.6e), magnitude at step %lld "
                "(sigma %.6e), ratio %.5f (expected 3)\n",
                (long long)s->step, s->event.sigma_max, (long long)m->step, m->event.sigma_max,
                double(m->step) / double(s->step));
    EXPECT_EQ(s->event.mode, BondBreakMode::kTensile);
    EXPECT_EQ(m->event.mode, BondBreakMode::kTensile);
    EXPECT_EQ(s->step, static_cast<std::int64_t>(std::floor(sigma_c / (3.0 * inc))) + 1);
    EXPECT_EQ(m->step, static_cast<std::int64_t>(std::floor(sigma_c / inc)) + 1);
    expectWithinOneIncrement(s->event.sigma_max, sigma_c, 3.0 * inc, "signed sigma at break");
    expectWithinOneIncrement(m->event.sigma_max, sigma_c, inc, "magnitude sigma at break");
}

// ---------------------------------------------------------------------------------------------
// rotate_with_pair. Phase 1: stretch the bond along x (F0 = S_n A * 1e-4 m = 2.09 N). Phase 2:
// rotate the pair rigidly by 90 degrees about z through its midpoint in 1e5 steps. The deck's
// prescribed velocities are constant, so the test steers them each step (the prescribed
// velocity is the chord to the next rotated position; the spin is the rotation rate).
//   rotate_with_pair = true:  the stored force turns with the pair: still a tension F0 along
//     the new axis, no shear. The incremental scheme reads v . n after the drift and so adds
//     d (1 - cos a) of stretch per step of angle a: 5e-4 F0 in total here, hence 2e-3.
//   rotate_with_pair = false (EDEM API example): the stored vector stays along global x, now
//     perpendicular to the axis: the particles feel it as a shear force of size F0.
// ---------------------------------------------------------------------------------------------

struct RotatedPair
{
    double f0;
    Vec3 force_a; ///< total bond force on particle 1 after the rotation
    Vec3 shear;   ///< stored shear force
    Vec3 normal;  ///< current unit axis a -> b
};

RotatedPair rotatePrestressed(bool rotate_with_pair)
{
    PairCase c;
    c.dt = 1e-7;
    c.sigma_c = c.tau_c = kHuge;
    c.rotate_with_pair = rotate_with_pair;
    c.axis = Vec3::UnitX();
    const double v = 0.1;
    const int n_stretch = 10000, n_rotate = 100000;
    c.v2 = v * Vec3::UnitX();
    Simulation sim = makePair(c);
    for (int s = 0; s < n_stretch; ++s)
        sim.step();
    const double f0 = sim.bonds().normal_force[0].norm();
    EXPECT_NEAR(f0 / (kSn * kArea * v * c.dt * n_stretch), 1.0, 1e-9);

    // The test drives the prescribed motion; Simulation exposes its particles read-only, and
    // the store it refers to is a non-const member, so writing through const_cast is defined.
    auto& p = const_cast<stalkdem::ParticleStore&>(sim.particles());
    const double angle = 0.5 * kPi / n_rotate;
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(angle, Vec3::UnitZ()).toRotationMatrix();
    for (int s = 0; s < n_rotate; ++s)
    {
        const Vec3 centre = 0.5 * (p.position[0] + p.position[1]);
        for (int i = 0; i < 2; ++i)
        {
            const Vec3 next = centre + rot * (p.position[i] - centre);
            p.prescribed_velocity[i] = (next - p.position[i]) / c.dt;
            p.prescribed_omega[i] = (angle / c.dt) * Vec3::UnitZ();
        }
        sim.step();
    }
    const Vec3 n = (p.position[1] - p.position[0]).normalized();
    EXPECT_NEAR(n.dot(Vec3::UnitY()), 1.0, 1e-12) << "rotated by 90 degrees";
    const auto& b = sim.bonds();
    return {f0, b.normal_force[0] + b.shear_force[0], b.shear_force[0], n};
}

TEST(BondBreakage, RotateWithPairKeepsForceAlongAxis)
{
    const RotatedPair r = rotatePrestressed(true);
    const double tension = r.force_a.dot(r.normal);
    const Vec3 lateral = r.force_a - tension * r.normal;
    std::printf("rotate_with_pair=true: F0 %.6e N, after 90 deg tension %.6e N (rel %.2e), "
                "lateral %.2e N, stored shear %.2e N\n",
                r.f0, tension, tension / r.f0 - 1.0, lateral.norm(), r.shear.norm());
    EXPECT_NEAR(tension / r.f0, 1.0, 2e-3);
    // The chord steered here is shorter than the arc the spins imply: the contact point slips
    // by d (a - sin a) ~ d a^3 / 6 per step, S_t A * 1e5 * 2.8e-18 m = 6e-10 N = 3e-10 F0 in
    // all; 1e-7 F0 leaves room for that and still fails for any stored shear of real size.
    EXPECT_LT(lateral.norm(), 1e-7 * r.f0);
    EXPECT_LT(r.shear.norm(), 1e-7 * r.f0);
}

TEST(BondBreakage, FixedFrameStoredForceBecomesShear)
{
    const RotatedPair r = rotatePrestressed(false);
    const double tension = r.force_a.dot(r.normal);
    const Vec3 lateral = r.force_a - tension * r.normal;
    std::printf("rotate_with_pair=false: F0 %.6e N, after 90 deg tension %.6e N, lateral %.6e N "
                "(along x: %.6e)\n",
                r.f0, tension, lateral.norm(), lateral.x());
    EXPECT_NEAR(lateral.norm() / r.f0, 1.0, 2e-3);
    EXPECT_NEAR(lateral.x() / r.f0, 1.0, 2e-3) << "the stored vector keeps its global direction";
    // What tension there is comes from the d (1 - cos a) increments, stored unrotated.
    EXPECT_LT(std::abs(tension), 2e-3 * r.f0);
}

} // namespace
