/// \file
/// A sphere released on an inclined plane given as an STL mesh ([[bodies]]): the plane is a grid
/// of 2 mm squares split into triangles, written flat and tilted by the deck's rotate_axis /
/// rotate_deg, so the contact point crosses grid lines, diagonals and vertices (or runs along
/// shared edges through vertices) while the sphere travels 20 mm down the slope.
///
/// Steel sphere (E = 208 GPa, nu = 0.30, rho = 7850 kg/m^3: Chung & Ooi 2011, test 5 values,
/// gap-methods guide sec. 4.1), R = 5 mm, on a steel plane inclined at alpha = 30 deg; e = 0.5
/// (damping settles the tangential spring), gravity 9.81 m/s^2. The sphere starts at rest at the
/// static Hertz overlap delta_0 = (3 m g cos alpha / (4 E* sqrt(R)))^(2/3) (Johnson 1985,
/// eq. 4.23), so there is no normal transient.
///
/// References (rigid-body mechanics of a sphere on an incline, e.g. Goldstein, Classical
/// Mechanics; the friction torque acts at the lever arm d = R - delta_0, the contact point lies on
/// the plane; I = 2/5 m R^2):
/// - mu > (2/7) tan alpha: rolling without slip, centre acceleration
///     a = g sin alpha / (1 + I / (m d^2))                     (= 5/7 g sin alpha for d = R)
///   friction force m (g sin alpha - a), angular velocity v / d;
/// - mu < (2/7) tan alpha: sliding, a = g (sin alpha - mu cos alpha), friction mu m g cos alpha,
///   spin-up rate mu m g cos alpha d / I.
/// The normal force is m g cos alpha in both regimes.
/// Measured: the centre's travel along the slope, sampled every 50 steps after a 5 ms settling
/// time, fitted by least squares with s0 + v0 t + a t^2 / 2. Tolerances (the brief): a within
/// 1 %; normal force within 0.1 % of m g cos alpha at every step after settling (a jump at an
/// edge or vertex would show); friction force and spin rate within 1 %; exactly one body
/// contact at every step.

#include "support/stl_text.hpp"

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <Eigen/Geometry>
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

// Steel, Chung & Ooi (2011) test 5 (guide sec. 4.1).
constexpr double kYoungs = 2.08e11, kPoisson = 0.30, kDensity = 7850.0;
constexpr double kRadius = 5e-3;     ///< m
constexpr double kGravity = 9.81;    ///< m/s^2
constexpr double kAngleDeg = 30.0;   ///< incline
constexpr double kCell = 2e-3;       ///< m, grid square
constexpr int kCells = 16;           ///< grid of 16 x 16 squares, 32 mm x 32 mm
constexpr double kGridStart = -6e-3; ///< m, first grid line (x and y, plane frame)
constexpr double kTravel = 20e-3;    ///< m, down the slope
constexpr double kSettle = 5e-3;     ///< s
constexpr double kDt = 1e-6;         ///< s, 0.19 of the Rayleigh step

double alpha()
{
    return kAngleDeg * std::numbers::pi / 180.0;
}

double mass()
{
    return kDensity * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
}

/// Static Hertz overlap under m g cos alpha; 1/E* = 2 (1 - nu^2)/E (same material).
double staticOverlap()
{
    const double e_star = kYoungs / (2.0 * (1.0 - kPoisson * kPoisson));
    return std::pow(3.0 * mass() * kGravity * std::cos(alpha()) /
                        (4.0 * e_star * std::sqrt(kRadius)),
                    2.0 / 3.0);
}

/// Rotation of the deck's rotate_axis = [0, 1, 0], rotate_deg = 30: plane-frame +x goes down
/// the slope, +z becomes the plane normal.
Eigen::Matrix3d tilt()
{
    return Eigen::AngleAxisd(alpha(), Vec3::UnitY()).toRotationMatrix();
}

/// Grid line k of the plane frame, exactly as squareGrid computes it.
double gridLine(int k)
{
    return kGridStart + k * kCell;
}

std::string deckText(double friction, const Vec3& position, const std::string& stl)
{
    return fmt::format(
        R"(
[simulation]
dt = {dt:.17g}
duration = 1.0
gravity = [0.0, 0.0, {g:.17g}]

[[materials]]
name = "steel"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}

[[interactions]]
materials = ["steel", "steel"]
restitution = 0.5
friction = {mu:.17g}

[[particle]]
material = "steel"
radius = {r:.17g}
position = [{x:.17g}, {y:.17g}, {z:.17g}]

[[bodies]]
name = "incline"
material = "steel"
[[bodies.meshes]]
file = "{stl}"
rotate_axis = [0.0, 1.0, 0.0]
rotate_deg = {deg:.17g}
)",
        fmt::arg("dt", kDt), fmt::arg("g", -kGravity), fmt::arg("E", kYoungs),
        fmt::arg("nu", kPoisson), fmt::arg("rho", kDensity), fmt::arg("mu", friction),
        fmt::arg("r", kRadius), fmt::arg("x", position.x()), fmt::arg("y", position.y()),
        fmt::arg("z", position.z()), fmt::arg("stl", stl), fmt::arg("deg", kAngleDeg));
}

/// Least-squares fit s = c0 + c1 t + c2 t^2 (normal equations, t centred for conditioning);
/// returns the acceleration 2 c2.
double fitAcceleration(const std::vector<double>& t, const std::vector<double>& s)
{
    double mean = 0.0;
    for (double x : t)
        mean += x;
    mean /= static_cast<double>(t.size());
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Vec3 b = Vec3::Zero();
    for (std::size_t k = 0; k < t.size(); ++k)
    {
        const double x = t[k] - mean;
        const Vec3 row(1.0, x, x * x);
        a += row * row.transpose();
        b += row * s[k];
    }
    return 2.0 * a.ldlt().solve(b)(2);
}

struct Result
{
    double accel = 0;              ///< m/s^2, fitted
    double max_normal_dev = 0;     ///< max |F_n / (m g cos alpha) - 1| after settling
    double max_friction_dev = 0;   ///< max |F_t / F_t,theory - 1| after settling
    double spin_check = 0;         ///< rolling: omega d / v - 1; sliding: spin rate / theory - 1
    std::size_t min_contacts = 99; ///< over all steps
    std::size_t max_contacts = 0;
    double lateral = 0;    ///< m, largest |y| drift of the centre
    double travelled = 0;  ///< m, along the slope
    int edges_crossed = 0; ///< grid lines x = const crossed by the contact point
};

Result run(double friction, double y0, const std::filesystem::path& stl, double friction_theory)
{
    const double d0 = staticOverlap();
    const Eigen::Matrix3d rot = tilt();
    const Vec3 down = rot * Vec3::UnitX(), normal = rot * Vec3::UnitZ();
    // Centre above plane-frame point (0, y0), at R - delta_0 from the plane.
    const Vec3 start = rot * Vec3(0.0, y0, kRadius - d0);
    const auto deck = stalkdem::deck::parseDeck(deckText(friction, start, stl.string()),
                                                fmt::format("incline-mu{}", friction));
    stalkdem::Simulation sim(deck.setup);
    const double weight_n = mass() * kGravity * std::cos(alpha());
    const bool rolling = friction > 2.0 / 7.0 * std::tan(alpha());
    Result r;
    std::vector<double> ts, ss;
    double omega_settle = NAN, t_settle = NAN;
    int last_cell = static_cast<int>(std::floor((0.0 - kGridStart) / kCell));
    const auto& p = sim.particles();
    while ((p.position[0] - start).dot(down) < kTravel && sim.time() < 1.0)
    {
        sim.step();
        const std::size_t contacts = sim.bodyContacts();
        r.min_contacts = std::min(r.min_contacts, contacts);
        r.max_contacts = std::max(r.max_contacts, contacts);
        const Vec3 rel = p.position[0] - start;
        r.lateral = std::max(r.lateral, std::abs(rel.y()));
        // Contact point (the foot of the centre) in the plane frame: x coordinate.
        const double foot_x = (rot.transpose() * p.position[0]).x();
        const int cell = static_cast<int>(std::floor((foot_x - kGridStart) / kCell));
        r.edges_crossed += cell != last_cell;
        last_cell = cell;
        if (sim.time() < kSettle)
            continue;
        const Vec3 on_particle = -sim.bodies().report(0).force;
        r.max_normal_dev =
            std::max(r.max_normal_dev, std::abs(on_particle.dot(normal) / weight_n - 1.0));
        // Friction on the particle points up the slope.
        r.max_friction_dev =
            std::max(r.max_friction_dev, std::abs(-on_particle.dot(down) / friction_theory - 1.0));
        const double spin = p.angular_velocity[0].y(); // rolling down +x about +y
        if (!std::isfinite(omega_settle))
        {
            omega_settle = spin;
            t_settle = sim.time();
        }
        if (sim.stepCount() % 50 == 0)
        {
            ts.push_back(sim.time());
            ss.push_back(rel.dot(down));
        }
    }
    r.travelled = (p.position[0] - start).dot(down);
    r.accel = fitAcceleration(ts, ss);
    const double d = kRadius - d0;
    const double spin = p.angular_velocity[0].y();
    if (rolling)
        r.spin_check = spin * d / p.velocity[0].dot(down) - 1.0;
    else
    {
        const double rate = (spin - omega_settle) / (sim.time() - t_settle);
        const double inertia = 0.4 * mass() * kRadius * kRadius;
        r.spin_check = rate / (friction * weight_n * d / inertia) - 1.0;
    }
    return r;
}

void checkRegime(double friction)
{
    const double a = alpha(), g = kGravity, m = mass();
    const double d = kRadius - staticOverlap();
    const bool rolling = friction > 2.0 / 7.0 * std::tan(a);
    const double a_theory = rolling ? g * std::sin(a) / (1.0 + 0.4 * kRadius * kRadius / (d * d))
                                    : g * (std::sin(a) - friction * std::cos(a));
    const double friction_theory =
        rolling ? m * (g * std::sin(a) - a_theory) : friction * m * g * std::cos(a);
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    const auto stl = stalkdem::test::writeAsciiStl(
        dir / "incline.stl", stalkdem::test::squareGrid(kCells, kCell, kGridStart, kGridStart));
    struct Path
    {
        const char* name;
        double y;
    };
    for (const Path& path :
         {Path{"along a grid line", gridLine(3)}, Path{"across edges", gridLine(3) + 0.37 * kCell}})
    {
        SCOPED_TRACE(path.name);
        const Result r = run(friction, path.y, stl, friction_theory);
        std::cout << fmt::format(
            "INCLINE {} mu = {} ({}), {}: a = {:.5f} m/s^2 (theory {:.5f}, error {:+.2e}); max "
            "|F_n/(m g cos a) - 1| = {:.1e}; max |F_t/theory - 1| = {:.1e}; spin check {:+.1e}; "
            "contacts {}..{}; {} grid lines crossed over {:.1f} mm; lateral drift {:.1e} m\n",
            kAngleDeg, friction, rolling ? "rolling" : "sliding", path.name, r.accel, a_theory,
            r.accel / a_theory - 1.0, r.max_normal_dev, r.max_friction_dev, r.spin_check,
            r.min_contacts, r.max_contacts, r.edges_crossed, 1e3 * r.travelled, r.lateral);
        EXPECT_GE(r.travelled, kTravel);
        EXPECT_GE(r.edges_crossed, 9); // 20 mm over 2 mm squares
        // Tolerances of the file header.
        EXPECT_NEAR(r.accel, a_theory, 0.01 * a_theory);
        EXPECT_LE(r.max_normal_dev, 1e-3);
        EXPECT_LE(r.max_friction_dev, 0.01);
        EXPECT_LE(std::abs(r.spin_check), 0.01);
        EXPECT_EQ(r.min_contacts, 1u);
        EXPECT_EQ(r.max_contacts, 1u);
        EXPECT_LE(r.lateral, 1e-12);
    }
}

TEST(StlIncline, RollsWithoutSlipAboveTheFrictionThreshold)
{
    // mu = 0.5 > (2/7) tan 30 deg = 0.165.
    checkRegime(0.5);
}

TEST(StlIncline, SlidesBelowTheFrictionThreshold)
{
    // mu = 0.05 < 0.165.
    checkRegime(0.05);
}

} // namespace
