/// \file
/// Bodies with prescribed motion ([[bodies]] motion = "rotation" and "translation") striking a
/// sphere at rest, gravity off, frictionless, and the prescribed kinematics in the BodyReport.
///
/// 1. A paddle (thin box STL, 180 mm x 10 mm x 40 mm) turning about the z axis at 600 rpm
///    strikes a steel sphere (Chung & Ooi 2011 test 5 steel: E = 208 GPa, nu = 0.30,
///    rho = 7850; R = 10 mm) resting in front of its face at distance x_c = 0.15 m from the axis
///    along the face. The face point at the contact moves along the face normal at omega x_c
///    (omega z x r projected on the normal). An immovable (prescribed) body and a sphere at rest:
///    the sphere leaves along the face normal at (1 + e) omega x_c (Newton's restitution for an
///    infinite-mass striker, e.g. Goldsmith, Impact 1960), without spin (frictionless).
///    Checked for e = 1 and e = 0.5 (1 %, the brief), with the paddle at full speed from t = 0
///    and during a linear ramp (ramp_time), where omega(t) = omega t / T_ramp at the middle of
///    the contact.
/// 2. The ramp itself: the reported angle and rate against the analytic ramp,
///      phi(t) = omega t^2 / (2 T) (t < T),  omega (t - T/2) (t >= T);  omega(t) = omega min(t/T,
///      1),
///    and a mesh vertex's world position against that rotation about the axis (1e-12).
/// 3. A plate moving with a velocity_table (piecewise-linear rows [t, vx, vy, vz], held outside
///    the table): the reported displacement against the exact integral of the table, computed
///    here segment by segment (1e-12 m); and the plate striking the sphere during the table's
///    constant-velocity phase: the sphere leaves at (1 + e) v_plate (1 %).
/// Time step: 2 % of the sphere's Rayleigh step (about 200 steps per contact).

#include "support/stl_text.hpp"

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

namespace
{

using stalkdem::Vec3;

constexpr double kSteelE = 2.08e11, kSteelNu = 0.30, kSteelRho = 7850.0; // Chung & Ooi test 5
constexpr double kRadius = 0.01;                                         ///< m
constexpr double kRpm = 600.0;
constexpr double kHalfThickness = 0.005; ///< m, paddle half thickness (y)
constexpr double kContactX = 0.15;       ///< m, sphere position along the face
constexpr double kGap = 1e-6;            ///< m

double omega()
{
    return kRpm * 2.0 * std::numbers::pi / 60.0;
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep()
{
    const double shear = kSteelE / (2.0 * (1.0 + kSteelNu));
    return std::numbers::pi * kRadius * std::sqrt(kSteelRho / shear) / (0.1631 * kSteelNu + 0.8766);
}

std::string head(double dt, double duration, double restitution)
{
    return fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = {T:.17g}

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
                       fmt::arg("dt", dt), fmt::arg("T", duration), fmt::arg("E", kSteelE),
                       fmt::arg("nu", kSteelNu), fmt::arg("rho", kSteelRho),
                       fmt::arg("e", restitution));
}

std::string particle(const Vec3& x)
{
    return fmt::format(R"(
[[particle]]
material = "steel"
radius = {r:.17g}
position = [{x:.17g}, {y:.17g}, {z:.17g}]
)",
                       fmt::arg("r", kRadius), fmt::arg("x", x.x()), fmt::arg("y", x.y()),
                       fmt::arg("z", x.z()));
}

std::string paddleBody(const std::string& file, const Vec3& axis_point, const Vec3& axis,
                       double ramp)
{
    return fmt::format(R"(
[[bodies]]
name = "paddle"
material = "steel"
motion = "rotation"
axis_point = [{px:.17g}, {py:.17g}, {pz:.17g}]
axis = [{ax:.17g}, {ay:.17g}, {az:.17g}]
rpm = {rpm:.17g}
ramp_time = {ramp:.17g}
[[bodies.meshes]]
file = "{file}"
)",
                       fmt::arg("px", axis_point.x()), fmt::arg("py", axis_point.y()),
                       fmt::arg("pz", axis_point.z()), fmt::arg("ax", axis.x()),
                       fmt::arg("ay", axis.y()), fmt::arg("az", axis.z()), fmt::arg("rpm", kRpm),
                       fmt::arg("ramp", ramp), fmt::arg("file", file));
}

/// Paddle along +x from the axis (the origin), its +y face leading for omega > 0 about +z.
std::vector<stalkdem::test::Triangle> paddleMesh()
{
    return stalkdem::test::box(Vec3(0.02, -kHalfThickness, -0.02), Vec3(0.2, kHalfThickness, 0.02));
}

struct Rebound
{
    Vec3 velocity, spin;
    double contact_time = NAN; ///< s, first step with a contact
    double release_time = NAN; ///< s, first step without a contact afterwards
    std::size_t max_contacts = 0;
};

/// Steps until the sphere has touched the body and left it again.
Rebound strike(stalkdem::Simulation& sim, std::int64_t max_steps)
{
    Rebound out;
    bool touched = false;
    for (std::int64_t s = 0; s < max_steps; ++s)
    {
        sim.step();
        const std::size_t c = sim.bodyContacts();
        out.max_contacts = std::max(out.max_contacts, c);
        if (c > 0 && !touched)
            out.contact_time = sim.time();
        touched = touched || c > 0;
        if (touched && c == 0)
        {
            out.release_time = sim.time();
            out.velocity = sim.particles().velocity[0];
            out.spin = sim.particles().angular_velocity[0];
            return out;
        }
    }
    ADD_FAILURE() << "no complete impact within " << max_steps << " steps";
    return out;
}

// ---------------------------------------------------------------------------------------------
// 1. Paddle impact

/// Sphere resting at polar angle phi_c in front of the +y face: the face reaches it after the
/// paddle has turned by phi_c (plus the 1 um gap).
void checkPaddleImpact(double restitution, double ramp, double phi_c_deg)
{
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    stalkdem::test::writeAsciiStl(dir / "paddle.stl", paddleMesh());
    const double phi_c = phi_c_deg * std::numbers::pi / 180.0;
    const Eigen::Matrix3d rot = Eigen::AngleAxisd(phi_c, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 centre = rot * Vec3(kContactX, kHalfThickness + kRadius + kGap, 0.0);
    const double dt = 0.02 * rayleighStep();
    const std::string text = head(dt, 1.0, restitution) + particle(centre) +
                             paddleBody("paddle.stl", Vec3::Zero(), Vec3::UnitZ(), ramp);
    const auto deck = stalkdem::deck::parseDeck(
        text, fmt::format("paddle-e{}-ramp{}", restitution, ramp), {}, dir);
    stalkdem::Simulation sim(deck.setup);
    const Rebound r = strike(sim, 1000000);
    // Paddle rate at the contact: full speed, or the ramp's omega t / T at the middle of the
    // contact (the centroid of the symmetric elastic Hertz force pulse).
    const double t_c = r.contact_time, t_mid = 0.5 * (r.contact_time + r.release_time);
    const double w = (ramp > 0.0 && t_mid < ramp) ? omega() * t_mid / ramp : omega();
    const double v_theory = (1.0 + restitution) * w * kContactX;
    const Vec3 n = rot * Vec3::UnitY(); // face normal at the contact
    const double speed = r.velocity.norm();
    std::cout << fmt::format(
        "PADDLE e = {} ramp {} s: contact at t = {:.6f} s, omega {:.4f} rad/s; sphere speed "
        "{:.6f} m/s (theory (1+e) omega x_c = {:.6f}, error {:+.2e}); angle to the normal "
        "{:.2e} rad; spin {:.1e} rad/s; contacts <= {}\n",
        restitution, ramp, t_c, w, speed, v_theory, speed / v_theory - 1.0,
        std::acos(std::min(1.0, r.velocity.dot(n) / speed)), r.spin.norm(), r.max_contacts);
    EXPECT_NEAR(speed, v_theory, 0.01 * v_theory); // 1 % (the brief)
    EXPECT_NEAR(r.velocity.dot(n), v_theory, 0.01 * v_theory);
    EXPECT_LT(std::acos(std::min(1.0, r.velocity.dot(n) / speed)), 0.01); // rad
    EXPECT_LT(r.spin.norm(), 1e-9);
    EXPECT_EQ(r.max_contacts, 1u);
    if (ramp > 0.0)
    {
        // The contact happened during the ramp, when the paddle had turned by about phi_c.
        EXPECT_LT(t_c, ramp);
        EXPECT_NEAR(0.5 * omega() * t_c * t_c / ramp, phi_c, 1e-3 * phi_c);
    }
}

TEST(RotatingPaddle, ElasticStrikeAtFullSpeed)
{
    checkPaddleImpact(1.0, 0.0, 10.0);
}

TEST(RotatingPaddle, DampedStrikeAtFullSpeed)
{
    checkPaddleImpact(0.5, 0.0, 10.0);
}

TEST(RotatingPaddle, ElasticStrikeDuringTheRamp)
{
    checkPaddleImpact(1.0, 0.05, 5.0);
}

// ---------------------------------------------------------------------------------------------
// 2. Ramp kinematics

TEST(RotatingPaddle, RampAngleAndRateMatchTheAnalyticRamp)
{
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    const auto mesh = paddleMesh();
    stalkdem::test::writeAsciiStl(dir / "paddle.stl", mesh);
    const double ramp = 0.02, dt = 1e-5;
    // An axis off the origin, given unnormalised; the sphere is far from the paddle.
    const Vec3 axis_point(0.01, 0.02, 0.0), axis(0.0, 0.0, 2.0);
    const std::string text = head(dt, 1.0, 1.0) + particle(Vec3(5.0, 5.0, 5.0)) +
                             paddleBody("paddle.stl", axis_point, axis, ramp);
    const auto deck = stalkdem::deck::parseDeck(text, "paddle-ramp", {}, dir);
    stalkdem::Simulation sim(deck.setup);
    const Vec3 corner = mesh[0][0]; // a vertex of the mesh at t = 0
    double max_angle_err = 0, max_rate_err = 0, max_vertex_err = 0;
    for (int s = 1; s <= 5000; ++s) // to 2.5 ramp times
    {
        sim.step();
        const double t = sim.time();
        const double phi = t < ramp ? 0.5 * omega() * t * t / ramp : omega() * (t - 0.5 * ramp);
        const double rate = omega() * std::min(t / ramp, 1.0);
        const stalkdem::mesh::BodyReport r = sim.bodies().report(0);
        max_angle_err = std::max(max_angle_err, std::abs(r.angle - phi));
        max_rate_err = std::max(max_rate_err, std::abs(r.angular_velocity - rate));
        const Vec3 expected =
            axis_point + Eigen::AngleAxisd(phi, Vec3::UnitZ()) * (corner - axis_point);
        max_vertex_err =
            std::max(max_vertex_err, (sim.bodies().pose(0).apply(corner) - expected).norm());
        EXPECT_LE(r.displacement.norm(), 1e-15); // the axis point does not move (round-off)
    }
    std::cout << fmt::format("PADDLE RAMP ({} s to {} rpm): max |angle - analytic| {:.1e} rad, "
                             "max |rate - analytic| {:.1e} rad/s, max vertex error {:.1e} m\n",
                             ramp, kRpm, max_angle_err, max_rate_err, max_vertex_err);
    EXPECT_LE(max_angle_err, 1e-12 * omega() * 2.5 * ramp);
    EXPECT_LE(max_rate_err, 1e-12 * omega());
    EXPECT_LE(max_vertex_err, 1e-12);
    EXPECT_EQ(sim.bodyContacts(), 0u);
}

// ---------------------------------------------------------------------------------------------
// 3. Velocity table

/// Exact displacement of a piecewise-linear velocity table (rows t, v), held at the first row
/// before it (from t = 0) and at the last row after it: trapezoids of the pieces up to t.
Vec3 tableDisplacement(const std::vector<std::array<double, 4>>& rows, double t)
{
    const auto vel = [&](std::size_t k) { return Vec3(rows[k][1], rows[k][2], rows[k][3]); };
    Vec3 d = std::min(t, rows.front()[0]) * vel(0);
    for (std::size_t k = 0; k + 1 < rows.size(); ++k)
    {
        const double t0 = rows[k][0], t1 = rows[k + 1][0];
        if (t <= t0)
            break;
        const double hi = std::min(t, t1);
        const Vec3 v_hi = vel(k) + (hi - t0) / (t1 - t0) * (vel(k + 1) - vel(k));
        d += 0.5 * (hi - t0) * (vel(k) + v_hi);
    }
    if (t > rows.back()[0])
        d += (t - rows.back()[0]) * vel(rows.size() - 1);
    return d;
}

std::string tableText(const std::vector<std::array<double, 4>>& rows)
{
    std::string s = "[";
    for (const auto& r : rows)
        s += fmt::format("[{:.17g}, {:.17g}, {:.17g}, {:.17g}], ", r[0], r[1], r[2], r[3]);
    return s + "]";
}

TEST(TranslatingPlate, VelocityTableDisplacementAndStrike)
{
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    // Plate: the face x = 0 pushes along +x; the second body carries a table with all three
    // components and a first row after t = 0, far from the sphere.
    stalkdem::test::writeAsciiStl(
        dir / "plate.stl", stalkdem::test::box(Vec3(-0.01, -0.05, -0.05), Vec3(0.0, 0.05, 0.05)));
    stalkdem::test::writeAsciiStl(dir / "far.stl",
                                  stalkdem::test::box(Vec3(3.0, 3.0, 3.0), Vec3(3.1, 3.1, 3.1)));
    // Accelerate to 2 m/s over 4 ms, hold to 8 ms, stop at 10 ms.
    const std::vector<std::array<double, 4>> plate{
        {0.0, 0.0, 0.0, 0.0}, {0.004, 2.0, 0.0, 0.0}, {0.008, 2.0, 0.0, 0.0}, {0.010, 0, 0, 0}};
    const std::vector<std::array<double, 4>> far{{0.002, 0.5, -1.0, 0.25},
                                                 {0.005, -1.5, 2.0, 0.0},
                                                 {0.006, -1.5, 2.0, 0.0},
                                                 {0.009, 3.0, 0.0, -2.0}};
    // The sphere 6 mm in front of the face: reached at t = 5 ms, in the constant phase.
    const double gap = 6e-3;
    const double dt = 0.02 * rayleighStep();
    const std::string text =
        head(dt, 1.0, 1.0) + particle(Vec3(gap + kRadius, 0.0, 0.0)) +
        fmt::format(R"(
[[bodies]]
name = "plate"
material = "steel"
motion = "translation"
velocity_table = {plate}
[[bodies.meshes]]
file = "plate.stl"

[[bodies]]
name = "far"
material = "steel"
motion = "translation"
velocity_table = {far}
[[bodies.meshes]]
file = "far.stl"
)",
                    fmt::arg("plate", tableText(plate)), fmt::arg("far", tableText(far)));
    const auto deck = stalkdem::deck::parseDeck(text, "plate-table", {}, dir);
    stalkdem::Simulation sim(deck.setup);
    double max_err = 0.0;
    bool touched = false, left = false;
    Vec3 v_out = Vec3::Zero();
    double t_contact = NAN;
    while (sim.time() < 0.012)
    {
        sim.step();
        const double t = sim.time();
        for (std::size_t b = 0; b < 2; ++b)
            max_err = std::max(max_err, (sim.bodies().report(b).displacement -
                                         tableDisplacement(b == 0 ? plate : far, t))
                                            .norm());
        const std::size_t c = sim.bodyContacts();
        if (c > 0 && !touched)
            t_contact = t;
        touched = touched || c > 0;
        if (touched && c == 0 && !left)
        {
            left = true;
            v_out = sim.particles().velocity[0];
        }
    }
    ASSERT_TRUE(left) << "the plate did not strike the sphere";
    const double v_plate = 2.0; // table value at the contact (constant phase)
    std::cout << fmt::format("PLATE velocity_table: max |displacement - exact integral| {:.1e} "
                             "m over 12 ms; contact at {:.5f} s; sphere leaves at {:.6f} m/s "
                             "(theory (1+e) v = {:.6f}, error {:+.2e})\n",
                             max_err, t_contact, v_out.x(), 2.0 * v_plate,
                             v_out.x() / (2.0 * v_plate) - 1.0);
    EXPECT_LE(max_err, 1e-12);
    EXPECT_GT(t_contact, 0.004);
    EXPECT_LT(t_contact, 0.008);
    EXPECT_NEAR(v_out.x(), 2.0 * v_plate, 0.01 * 2.0 * v_plate); // 1 % (the brief)
    EXPECT_NEAR(v_out.y(), 0.0, 1e-9);
    EXPECT_NEAR(v_out.z(), 0.0, 1e-9);
}

} // namespace
