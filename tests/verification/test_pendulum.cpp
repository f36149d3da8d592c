/// \file
/// A pivot body ([[bodies]] motion = "pivot"): a hammer made of two STL meshes (an arm and a
/// box head) on a horizontal axis, with its mass, moment of inertia and centre of mass from the
/// deck. The deck needs particles, so the free-swing runs hold one sphere far away, fixed with
/// [[motion]] fix = ["translation", "rotation"].
///
/// 1. Free swing under gravity from theta_0 = 60, 90, 150 deg. Period of the rigid pendulum
///    (exact; e.g. Landau & Lifshitz, Mechanics, sec. 11 problem 1):
///      T = 4 sqrt(I / (m g l)) K(sin(theta_0 / 2)),   K = complete elliptic integral of the
///      first kind (std::comp_ellint_1, modulus k), l = pivot to centre of mass.
///    Measured between the 1st and 3rd passages through theta = 0 (linear interpolation between
///    steps, where theta'' = 0). Tolerance 0.1 % (the brief). Energy: the BodyReport's kinetic +
///    potential must stay constant to 1e-6 of the swing energy m g l (1 - cos theta_0), and
///    equal 1/2 I omega^2 and -m g . c computed here from the reported angle and rate.
///
/// 2. Impact at the bottom of the swing on a steel sphere at rest, frictionless. Gravity is off:
///    rigid-impact theory assumes no finite forces during the impact, and without gravity the
///    sphere waits at rest without a support and the hammer arrives at the bottom with the
///    rate it was given. The head's face is vertical at the bottom, so the contact normal is
///    perpendicular to the arm, at lever arm L (the contact point's depth below the pivot).
///    Rigid-impact theory (e.g. Goldsmith, Impact 1960, ch. 2; angular momentum about the pivot
///    and Newton's restitution at the contact point):
///      omega' = omega (I - e m L^2) / (I + m L^2),   v = (1 + e) I omega L / (I + m L^2),
///    with angular momentum I omega = I omega' + m L v conserved. Tolerances: omega' and v
///    within 1 % (the brief); angular momentum about the pivot within 1e-6; for e = 1 the
///    kinetic energy within 1e-4 and the reported work on the particles equal to the sphere's
///    kinetic energy within 1e-3.
///    Restitution: the kernel's damping uses the particle's mass, as for an immovable wall
///    (EDEM treats geometry so), while a pivot has the finite effective mass
///    m* = (1/m + L^2/I)^(-1) at the contact. The damped Hertz ODE with coefficient
///    2 sqrt(5/6) |beta| sqrt(S_n m) acting on mass m* has the restitution of
///    beta' = beta sqrt(m / m*) (Tsuji et al. 1992 scaling; the unclamped model returns exactly
///    the e that its beta encodes, test_restitution.cpp), i.e. e' = exp(beta' pi /
///    sqrt(1 - beta'^2)). The e = 0.5 case is checked against theory with e' and prints e' - e.
///    Time step: 1 % of the sphere's Rayleigh step.

#include "support/stl_text.hpp"

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

namespace
{

using stalkdem::Vec3;

// Hammer: mass data given in the deck (the meshes only carry the contact geometry).
constexpr double kMass = 2.0;          ///< kg
constexpr double kInertia = 0.5;       ///< kg m^2 about the pivot axis
constexpr double kArm = 0.45;          ///< m, pivot to centre of mass (straight down)
constexpr double kHeadDepth = 0.5;     ///< m, pivot to the middle of the head
constexpr double kHeadHalf = 0.05;     ///< m, half width of the head along x
constexpr double kGravity = 9.81;      ///< m/s^2
constexpr double kSteelE = 2.08e11;    ///< Pa, Chung & Ooi (2011) test 5 steel
constexpr double kSteelNu = 0.30;      ///< -
constexpr double kSteelRho = 7850.0;   ///< kg/m^3
constexpr double kSphereRadius = 0.02; ///< m

/// Hammer meshes: an arm along -z from the pivot (origin) and a box head around z = -0.5 m.
void writeHammer(const std::filesystem::path& dir)
{
    using stalkdem::test::box;
    stalkdem::test::writeAsciiStl(dir / "arm.stl",
                                  box(Vec3(-0.005, -0.005, -0.45), Vec3(0.005, 0.005, 0.0)));
    stalkdem::test::writeAsciiStl(dir / "head.stl", box(Vec3(-kHeadHalf, -0.02, -kHeadDepth - 0.05),
                                                        Vec3(kHeadHalf, 0.02, -kHeadDepth + 0.05)));
}

/// The hammer body; `angle_deg`, `omega`: initial state.
std::string hammerTables(double angle_deg, double omega)
{
    return fmt::format(R"(
[[bodies]]
name = "hammer"
material = "steel"
motion = "pivot"
axis_point = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
mass = {m:.17g}
moment_of_inertia = {i:.17g}
center_of_mass = [0.0, 0.0, {c:.17g}]
angle_deg = {a:.17g}
angular_velocity = {w:.17g}
[[bodies.meshes]]
file = "arm.stl"
[[bodies.meshes]]
file = "head.stl"
)",
                       fmt::arg("m", kMass), fmt::arg("i", kInertia), fmt::arg("c", -kArm),
                       fmt::arg("a", angle_deg), fmt::arg("w", omega));
}

std::string steelTables(double restitution)
{
    return fmt::format(R"(
[[materials]]
name = "steel"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}

[[interactions]]
materials = ["steel", "steel"]
restitution = {e:.17g}
friction = 0.0
)",
                       fmt::arg("E", kSteelE), fmt::arg("nu", kSteelNu), fmt::arg("rho", kSteelRho),
                       fmt::arg("e", restitution));
}

// ---------------------------------------------------------------------------------------------
// 1. Free swing

std::string swingDeck(double theta0_deg, double dt)
{
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 10.0
gravity = [0.0, 0.0, {g:.17g}]
{steel}
[[particle]]
material = "steel"
radius = 0.01
position = [10.0, 0.0, 10.0]

[[motion]]
ids = [1]
fix = ["translation", "rotation"]
{hammer}
)",
                       fmt::arg("dt", dt), fmt::arg("g", -kGravity),
                       fmt::arg("steel", steelTables(1.0)),
                       fmt::arg("hammer", hammerTables(theta0_deg, 0.0)));
}

struct Swing
{
    double period = NAN;
    double max_energy_drift = 0;  ///< relative to the swing energy
    double max_report_error = 0;  ///< kinetic/potential vs 1/2 I w^2, -m g . c (relative)
    std::size_t max_contacts = 0; ///< must stay 0
    double particle_moved = 0;    ///< m
};

Swing swing(double theta0_deg, double dt, const std::filesystem::path& dir)
{
    const auto deck = stalkdem::deck::parseDeck(swingDeck(theta0_deg, dt),
                                                fmt::format("swing{}", theta0_deg), {}, dir);
    stalkdem::Simulation sim(deck.setup);
    const Vec3 particle0 = sim.particles().position[0];
    const double theta0 = theta0_deg * std::numbers::pi / 180.0;
    const double swing_energy = kMass * kGravity * kArm * (1.0 - std::cos(theta0));
    const auto energy = [&]
    {
        const stalkdem::mesh::BodyReport r = sim.bodies().report(0);
        return r.kinetic + r.potential;
    };
    const double e0 = energy();
    Swing out;
    std::vector<double> crossings;
    double t_prev = sim.time(), a_prev = sim.bodies().report(0).angle;
    EXPECT_NEAR(a_prev, theta0, 1e-15);
    while (crossings.size() < 3 && sim.time() < 10.0)
    {
        sim.step();
        const stalkdem::mesh::BodyReport r = sim.bodies().report(0);
        out.max_energy_drift =
            std::max(out.max_energy_drift, std::abs(r.kinetic + r.potential - e0) / swing_energy);
        // Independent energies: 1/2 I w^2 and m g l (-cos theta) (potential = -m g . c with
        // c = l (-sin theta, 0, -cos theta) for a rotation about +y).
        const double kin = 0.5 * kInertia * r.angular_velocity * r.angular_velocity;
        const double pot = -kMass * kGravity * kArm * std::cos(r.angle);
        out.max_report_error =
            std::max({out.max_report_error, std::abs(r.kinetic - kin) / swing_energy,
                      std::abs(r.potential - pot) / swing_energy});
        out.max_contacts = std::max(out.max_contacts, sim.bodyContacts());
        const double t = sim.time();
        if ((a_prev > 0.0) != (r.angle > 0.0))
            crossings.push_back(t_prev + (0.0 - a_prev) * (t - t_prev) / (r.angle - a_prev));
        t_prev = t;
        a_prev = r.angle;
    }
    if (crossings.size() == 3)
        out.period = crossings[2] - crossings[0];
    out.particle_moved = (sim.particles().position[0] - particle0).norm();
    return out;
}

TEST(Pendulum, FreeSwingPeriodAndEnergy)
{
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    writeHammer(dir);
    const double dt = 1e-4; // about 15 000 steps per small-amplitude period
    for (double deg : {60.0, 90.0, 150.0})
    {
        SCOPED_TRACE(fmt::format("theta0 = {} deg", deg));
        const double k = std::sin(0.5 * deg * std::numbers::pi / 180.0);
        const double exact =
            4.0 * std::sqrt(kInertia / (kMass * kGravity * kArm)) * std::comp_ellint_1(k);
        const Swing s = swing(deg, dt, dir);
        std::cout << fmt::format(
            "PENDULUM theta0 = {:5.1f} deg: period {:.6f} s (exact {:.6f}, error {:+.2e}; "
            "small-amplitude {:.6f}); max energy drift {:.2e} of the swing energy; report "
            "energies vs 1/2 I w^2, -m g.c: {:.1e}\n",
            deg, s.period, exact, s.period / exact - 1.0,
            2.0 * std::numbers::pi * std::sqrt(kInertia / (kMass * kGravity * kArm)),
            s.max_energy_drift, s.max_report_error);
        EXPECT_NEAR(s.period, exact, 1e-3 * exact); // 0.1 % (the brief)
        EXPECT_LE(s.max_energy_drift, 1e-6);
        EXPECT_LE(s.max_report_error, 1e-9);
        EXPECT_EQ(s.max_contacts, 0u);
        EXPECT_EQ(s.particle_moved, 0.0);
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Impact on a sphere at the bottom of the swing

constexpr double kOmega = 2.0; ///< rad/s, hammer rate at impact (head face at 1 m/s)

std::string impactDeck(double restitution, double dt)
{
    // Sphere centre level with the middle of the head, 1 um in front of its -x face (the face
    // that leads for omega > 0 about +y).
    const double x = -kHeadHalf - kSphereRadius - 1e-6;
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1.0
{steel}
[[particle]]
material = "steel"
radius = {r:.17g}
position = [{x:.17g}, 0.0, {z:.17g}]
{hammer}
)",
                       fmt::arg("dt", dt), fmt::arg("steel", steelTables(restitution)),
                       fmt::arg("r", kSphereRadius), fmt::arg("x", x), fmt::arg("z", -kHeadDepth),
                       fmt::arg("hammer", hammerTables(0.0, kOmega)));
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep()
{
    const double shear = kSteelE / (2.0 * (1.0 + kSteelNu));
    return std::numbers::pi * kSphereRadius * std::sqrt(kSteelRho / shear) /
           (0.1631 * kSteelNu + 0.8766);
}

double sphereMass()
{
    return kSteelRho * 4.0 / 3.0 * std::numbers::pi * std::pow(kSphereRadius, 3);
}

/// Restitution of the kernel's damping on a contact of effective mass m_star (file header).
double effectiveRestitution(double e, double m_star)
{
    if (e >= 1.0)
        return 1.0;
    const double l = std::log(e);
    const double beta = l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
    const double b = beta * std::sqrt(sphereMass() / m_star);
    return std::exp(b * std::numbers::pi / std::sqrt(1.0 - b * b));
}

void checkImpact(double restitution)
{
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    writeHammer(dir);
    const double dt = 0.01 * rayleighStep();
    const auto deck = stalkdem::deck::parseDeck(impactDeck(restitution, dt),
                                                fmt::format("hammer-e{}", restitution), {}, dir);
    stalkdem::Simulation sim(deck.setup);
    const auto& p = sim.particles();
    const double m = sphereMass(), i = kInertia;
    /// Angular momentum about the pivot (origin) along +y: I omega + (r x m v)_y.
    const auto momentum = [&]
    {
        const Vec3 r = p.position[0], v = p.velocity[0];
        return i * sim.bodies().report(0).angular_velocity + m * (r.z() * v.x() - r.x() * v.z());
    };
    const double l0 = momentum();
    const double k0 = sim.bodies().report(0).kinetic;
    bool touched = false;
    double lever = NAN, max_momentum_dev = 0.0;
    std::size_t max_contacts = 0;
    for (std::int64_t s = 0; s < 100000; ++s)
    {
        sim.step();
        max_momentum_dev = std::max(max_momentum_dev, std::abs(momentum() - l0) / l0);
        const std::size_t c = sim.bodyContacts();
        max_contacts = std::max(max_contacts, c);
        if (c > 0 && !touched)
            lever = -p.position[0].z(); // depth of the contact point (level with the centre)
        touched = touched || c > 0;
        if (touched && c == 0)
            break;
    }
    ASSERT_TRUE(touched && sim.bodyContacts() == 0) << "the impact did not finish";
    const stalkdem::mesh::BodyReport r = sim.bodies().report(0);
    const double ml2 = m * lever * lever;
    const double m_star = 1.0 / (1.0 / m + lever * lever / i);
    const double e_eff = effectiveRestitution(restitution, m_star);
    const double w_theory = kOmega * (i - e_eff * ml2) / (i + ml2);
    const double v_theory = (1.0 + e_eff) * i * kOmega * lever / (i + ml2);
    const double v = -p.velocity[0].x(); // the sphere leaves along -x
    const double sphere_kinetic = 0.5 * m * p.velocity[0].squaredNorm();
    // Measured restitution at the contact point: (v - omega' L) / (omega L).
    const double e_measured = (v - r.angular_velocity * lever) / (kOmega * lever);
    std::cout << fmt::format(
        "PENDULUM IMPACT e = {}: lever {:.6f} m, m* = {:.4f} kg, e' = {:.5f} (e' - e = {:+.4f}), "
        "measured {:.5f}; omega' {:.6f} rad/s (theory {:.6f}, error {:+.2e}); v {:.6f} m/s "
        "(theory {:.6f}, error {:+.2e}); |v_z / v_x| {:.1e}; angular momentum drift {:.1e}; "
        "kinetic {:.6f} J -> {:.6f} J; work on particles {:.6f} J vs sphere kinetic {:.6f} J; "
        "contacts <= {}\n",
        restitution, lever, m_star, e_eff, e_eff - restitution, e_measured, r.angular_velocity,
        w_theory, r.angular_velocity / w_theory - 1.0, v, v_theory, v / v_theory - 1.0,
        std::abs(p.velocity[0].z() / p.velocity[0].x()), max_momentum_dev, k0,
        r.kinetic + sphere_kinetic, r.work_on_particles, sphere_kinetic, max_contacts);
    EXPECT_NEAR(lever, kHeadDepth, 1e-9);
    EXPECT_EQ(max_contacts, 1u);
    // Tolerances of the file header.
    EXPECT_NEAR(r.angular_velocity, w_theory, 0.01 * std::abs(w_theory));
    EXPECT_NEAR(v, v_theory, 0.01 * v_theory);
    EXPECT_LE(max_momentum_dev, 1e-6);
    if (restitution >= 1.0)
    {
        EXPECT_NEAR(r.kinetic + sphere_kinetic, k0, 1e-4 * k0);
        EXPECT_NEAR(r.work_on_particles, sphere_kinetic, 1e-3 * sphere_kinetic);
        EXPECT_NEAR(k0 - r.kinetic, sphere_kinetic, 1e-3 * sphere_kinetic);
    }
}

TEST(Pendulum, ElasticImpactOnSphereAtTheBottom)
{
    checkImpact(1.0);
}

TEST(Pendulum, DampedImpactOnSphereAtTheBottom)
{
    checkImpact(0.5);
}

} // namespace
