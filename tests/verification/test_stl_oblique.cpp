/// \file
/// Oblique and spinning impacts of a sphere on a plane given as an STL mesh ([[bodies]]),
/// after Chung & Ooi (2011), Granular Matter 13, 643-656 (parameters: gap-methods guide,
/// sec. 4.1):
///
/// Test 4, oblique impact, constant speed |v| = 3.9 m/s at angle theta from the normal (5 to 80
/// deg, sticking and sliding regimes), no initial spin: aluminium oxide sphere (E = 380 GPa,
/// nu = 0.23, rho = 4000, R = 2.5 mm) on an aluminium alloy plane (70 GPa, 0.33, 2700),
/// mu = 0.092. e = 1 here (as in test_oblique_impact.cpp) so that the normal impulse is exactly
/// 2 m v_n and the model has no tangential damping.
///
/// Test 6, normal impact v_n = 0.2 m/s of a sphere spinning at omega_0 (no tangential velocity),
/// R omega_0 / v_n from 0.5 to 8: aluminium alloy (70 GPa, 0.33, 2700) and nylon (2.5 GPa,
/// 0.40, 1000) spheres, R = 0.1 m, mu = 0.4, on a rigid plane (E = 1000 E_sphere, same nu);
/// with e = 1 (all regimes) and with Chung & Ooi's e = 0.5 (gross sliding only, see below).
///
/// The STL plane is a grid of squares split into two triangles (40 um squares for test 4, so
/// that the contact point crosses grid lines, diagonals and vertices while the sphere slides or
/// rolls during the impact; 2 mm squares for test 6, whose 0.1 m sphere would otherwise touch
/// thousands of triangles at once). One placement per case puts the contact path on a grid
/// line (along shared edges, through vertices), the other makes it cross an edge. Each STL run
/// is checked in lockstep against the same impact on an analytic [[walls]] plane: contact force
/// at every step and the rebound state must agree to 1e-9 relative, with exactly one contact
/// at all times.
///
/// References, computed here:
/// - Rigid-body impact theory (Maw, Barber & Fawcett 1976; Chung & Ooi sec. 3.4 and their
///   tests 4 and 6) for gross sliding throughout the contact. Tangential impulse mu J_n^+,
///   where J_n^+ is the impulse of the repulsive part of the normal force (the Coulomb limit is
///   mu max(F_n, 0); for e = 1, J_n^+ = 2 m v_n). With I = 2/5 m R^2:
///     test 4: v_t' = v_t - mu J_n^+/m,  omega' = (5/2) mu J_n^+/(m R)   [tan theta >
///             3.5 mu (1 + e): e_t = 1 - mu (1 + e) / tan theta, the guide's formula]
///     test 6: v_t' = mu J_n^+/m,        omega' = omega_0 - (5/2) mu J_n^+/(m R)  [R omega_0 >
///             3.5 mu J_n^+/m, the guide's V_st/V_n >= 3.5 mu (1 + e)]
///   J_n^+ comes from the normal ODE of the damped Hertz contact (below); for e = 1 it is
///   2 m v_n. In gross sliding the friction force must also oppose the contact-point slip.
/// - Below the sliding threshold rigid-body theory (rolling at exit, e_t = 5/7) does not hold
///   for a compliant contact (Maw et al.: tangential compliance makes e_t dip and even reverse).
///   The reference there is the contact model itself, EDEM's Hertz-Mindlin (no slip) (Altair
///   EDEM help; Tsuji et al. 1992; Mindlin 1949) for a sphere on a plane that does not move,
///   integrated by this test at 200 000 steps per contact (converged to 1e-6, checked):
///     F_n = 4/3 E* sqrt(R delta) delta + 2 sqrt(5/6) |beta| sqrt(S_n m) d(delta)/dt,
///     S_n = 2 E* sqrt(R delta); F_t = -S_t s (e = 1: no tangential damping),
///     S_t = 8 G* sqrt(R delta), s = accumulated slip of the contact point, |F_t| <= mu
///     max(F_n, 0) (sliding holds the spring at the limit); 1/E* = sum (1 - nu^2)/E, 1/G* =
///     sum (2 - nu)/G; the friction torque acts at the lever arm R - delta (the contact point
///     on the plane). Tangential results are compared with it for e = 1 only: with damping,
///     how the spring is reset at the Coulomb limit is a modelling choice.
/// Tolerances (as test_oblique_impact.cpp): gross sliding 1 % relative on v_t' and omega'
/// against rigid-body theory; every case 1 % of the incoming scale (v_t and v_t/R in test 4;
/// R omega_0 and omega_0 in test 6) against the model ODE; e_n within 1e-3 of the ODE's.
/// Time step: 1 % of the Rayleigh step.
///
/// The e = 0.5 tests of test 6 found a kernel bug (friction pointing along the slip at contact
/// onset; see checkDampedTest6), fixed in hertz_mindlin.hpp: now within 1.1e-4 (v_t') and
/// 4.4e-4 (omega') of rigid-body theory, 10-16 % off before.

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

struct Material
{
    const char* name;
    double youngs, poisson, density;
};

// Chung & Ooi (2011), guide sec. 4.1.
constexpr Material kAlOxide{"al_oxide", 3.8e11, 0.23, 4000.0};   // test 4 sphere
constexpr Material kAlAlloy33{"al_alloy", 7.0e10, 0.33, 2700.0}; // test 4 plane, test 6 sphere
constexpr Material kNylon{"nylon", 2.5e9, 0.40, 1000.0};         // test 6 sphere
constexpr double kGap = 1e-6;                                    ///< m, surface gap at t = 0
constexpr double kLockstepTolerance = 1e-9;

/// One impact: sphere and plane materials, radius, restitution, friction.
struct Impact
{
    Material sphere, plane;
    double radius, restitution, friction;

    double mass() const
    {
        return sphere.density * 4.0 / 3.0 * std::numbers::pi * std::pow(radius, 3);
    }
    double inertia() const { return 0.4 * mass() * radius * radius; }
    /// 1/E* = sum (1 - nu^2)/E (Hertz; Johnson 1985 eq. 4.22).
    double effYoungs() const
    {
        return 1.0 / ((1.0 - sphere.poisson * sphere.poisson) / sphere.youngs +
                      (1.0 - plane.poisson * plane.poisson) / plane.youngs);
    }
    /// 1/G* = sum (2 - nu)/G, G = E / (2 (1 + nu)) (EDEM's Hertz-Mindlin).
    double effShear() const
    {
        const auto g = [](const Material& m) { return m.youngs / (2.0 * (1.0 + m.poisson)); };
        return 1.0 / ((2.0 - sphere.poisson) / g(sphere) + (2.0 - plane.poisson) / g(plane));
    }
    /// beta = ln e / sqrt(ln^2 e + pi^2) (EDEM; Tsuji et al. 1992).
    double beta() const
    {
        if (restitution >= 1.0)
            return 0.0;
        const double l = std::log(restitution);
        return l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
    }
    /// Hertz contact time 2.868 (m^2 / (E*^2 R v))^(1/5) (Johnson 1985), for step sizes.
    double contactTime(double vn) const
    {
        return 2.868 * std::pow(mass() * mass() / (effYoungs() * effYoungs() * radius * vn), 0.2);
    }
    /// Rayleigh step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
    double rayleighStep() const
    {
        const double g = sphere.youngs / (2.0 * (1.0 + sphere.poisson));
        return std::numbers::pi * radius * std::sqrt(sphere.density / g) /
               (0.1631 * sphere.poisson + 0.8766);
    }
};

/// Rebound state, x-z plane: plane z = 0, normal +z, spin about +y.
struct Outcome
{
    double vx = 0, vz = 0, wy = 0;
    double jn_plus = 0; ///< N s, impulse of max(F_n, 0)
};

/// The model ODE of the header for a sphere whose centre starts at height R (touching), with
/// velocity (vx, 0, vz), vz < 0, and spin wy about +y; velocity-Verlet steps of t_c / n_steps.
Outcome modelOde(const Impact& c, double vx, double vz, double wy, int n_steps)
{
    const double m = c.mass(), inertia = c.inertia(), r = c.radius;
    const double es = c.effYoungs(), gs = c.effShear(), mu = c.friction;
    const double damp = -2.0 * std::sqrt(5.0 / 6.0) * c.beta(); // >= 0
    const double h = c.contactTime(-vz) / n_steps;
    struct Load
    {
        double fx = 0, fz = 0, ty = 0, fn = 0;
    };
    double z = r, s = 0.0; // s: accumulated slip of the sphere's contact point along x
    // Loads at height z with velocities (ux, uz, w); updates the slip spring s.
    const auto load = [&](double zz, double ux, double uz, double w, double dt)
    {
        Load l;
        const double delta = r - zz;
        if (delta <= 0.0)
        {
            s = 0.0;
            return l;
        }
        const double arm = zz; // centre to contact point, R - delta
        const double sqrt_rd = std::sqrt(r * delta);
        const double sn = 2.0 * es * sqrt_rd, st = 8.0 * gs * sqrt_rd;
        l.fn = 2.0 / 3.0 * sn * delta - damp * std::sqrt(sn * m) * uz; // uz < 0: approach
        const double slip = ux - w * arm; // contact-point velocity of the sphere
        s += slip * dt;
        const double ct = damp * std::sqrt(st * m);
        double ft = -st * s - ct * slip;
        const double limit = mu * std::max(l.fn, 0.0);
        if (std::abs(ft) > limit)
        {
            // Gross sliding: the friction force is the Coulomb limit, opposing the trial force
            // (the slip), and the spring holds that force. Unambiguous for e = 1 (no damping),
            // the only case in which the tests compare tangential results with this ODE; with
            // damping, how the spring is reset is a modelling choice (see ChungOoiTest6Stl).
            ft = std::copysign(limit, ft);
            s = -ft / st;
        }
        l.fx = ft;
        l.fz = l.fn;
        l.ty = -arm * ft; // (R - delta)(-z) x (F_t x): spin about +y
        return l;
    };
    Outcome o;
    Load l = load(z, vx, vz, wy, 0.0);
    bool touched = false;
    for (int k = 0; k < 100 * n_steps; ++k)
    {
        vx += 0.5 * h * l.fx / m;
        vz += 0.5 * h * l.fz / m;
        wy += 0.5 * h * l.ty / inertia;
        z += h * vz;
        const double fn_old = std::max(l.fn, 0.0);
        l = load(z, vx, vz, wy, h);
        o.jn_plus += 0.5 * h * (fn_old + std::max(l.fn, 0.0));
        vx += 0.5 * h * l.fx / m;
        vz += 0.5 * h * l.fz / m;
        wy += 0.5 * h * l.ty / inertia;
        touched = touched || z < r;
        if (touched && z >= r)
        {
            o.vx = vx;
            o.vz = vz;
            o.wy = wy;
            return o;
        }
    }
    ADD_FAILURE() << "model ODE: the contact did not end";
    return o;
}

std::string deckText(const Impact& c, double dt, const Vec3& x, const Vec3& v, double wy,
                     const std::string& stl)
{
    std::string text = fmt::format(
        R"(
[simulation]
dt = {dt:.17g}
duration = 1.0

[[materials]]
name = "{s}"
youngs_modulus = {Es:.17g}
poisson_ratio = {nus:.17g}
density = {rhos:.17g}

[[materials]]
name = "plane"
youngs_modulus = {Ep:.17g}
poisson_ratio = {nup:.17g}
density = {rhop:.17g}

[[interactions]]
materials = ["{s}", "{s}"]
restitution = {e:.17g}
friction = {mu:.17g}

[[interactions]]
materials = ["{s}", "plane"]
restitution = {e:.17g}
friction = {mu:.17g}

[[particle]]
material = "{s}"
radius = {r:.17g}
position = [{x:.17g}, {y:.17g}, {z:.17g}]
velocity = [{vx:.17g}, {vy:.17g}, {vz:.17g}]
angular_velocity = [0.0, {wy:.17g}, 0.0]
)",
        fmt::arg("dt", dt), fmt::arg("s", c.sphere.name), fmt::arg("Es", c.sphere.youngs),
        fmt::arg("nus", c.sphere.poisson), fmt::arg("rhos", c.sphere.density),
        fmt::arg("Ep", c.plane.youngs), fmt::arg("nup", c.plane.poisson),
        fmt::arg("rhop", c.plane.density), fmt::arg("e", c.restitution), fmt::arg("mu", c.friction),
        fmt::arg("r", c.radius), fmt::arg("x", x.x()), fmt::arg("y", x.y()), fmt::arg("z", x.z()),
        fmt::arg("vx", v.x()), fmt::arg("vy", v.y()), fmt::arg("vz", v.z()), fmt::arg("wy", wy));
    if (stl.empty())
        text += R"(
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "plane"
)";
    else
        text += fmt::format(R"(
[[bodies]]
name = "plane"
material = "plane"
[[bodies.meshes]]
file = "{}"
)",
                            stl);
    return text;
}

/// A fine grid of n x n squares of side h centred on the origin; grid line k is at
/// -n h / 2 + k h, computed as squareGrid does, so positions on it are bit-exact.
struct FineGrid
{
    int n;
    double h;
    double x0() const { return -0.5 * n * h; }
    double line(int k) const { return x0() + k * h; }
};

struct Measured
{
    Outcome stl, wall;
    double max_force_diff = 0; ///< N, STL vs wall, any step
    double f_max = 0;
    std::size_t max_contacts = 0;
    bool contact_missing = false;
    double max_lateral = 0; ///< m, largest |x|, |y| of the sphere centre while in contact
    /// Largest friction force (STL run, in units of mu F_n) that pointed along the slip of the
    /// contact point rather than against it, over the steps with a clear slip.
    double worst_friction_along_slip = 0;
};

/// Runs the STL deck and the wall deck in lockstep until the sphere has left the plane.
/// Friction direction: judged only at steps whose contact-point slip exceeds `slip_judged`
/// (gross sliding, where elastic recoil of the tangential spring cannot reverse the slip).
Measured runPair(const stalkdem::deck::Deck& stl_deck, const stalkdem::deck::Deck& wall_deck,
                 double radius, double friction, double slip_judged)
{
    stalkdem::Simulation sim(stl_deck.setup), wall(wall_deck.setup);
    Measured out;
    bool touched = false;
    for (std::int64_t s = 0; s < 1000000; ++s)
    {
        sim.step();
        wall.step();
        const auto& p = sim.particles();
        const Vec3 f_stl = -sim.bodies().report(0).force; // on the sphere
        const Vec3 f_wall = wall.wallForce(0);
        out.max_force_diff = std::max(out.max_force_diff, (f_stl - f_wall).norm());
        out.f_max = std::max(out.f_max, f_wall.norm());
        out.max_contacts = std::max(out.max_contacts, sim.bodyContacts());
        const double overlap = radius - p.position[0].z();
        out.contact_missing = out.contact_missing || (overlap > 0.0 && sim.bodyContacts() != 1);
        if (overlap > 0.0)
        {
            out.max_lateral = std::max(
                {out.max_lateral, std::abs(p.position[0].x()), std::abs(p.position[0].y())});
            // Contact-point velocity along x: v_x - omega_y (R - delta) (plane at z = 0).
            const double slip = p.velocity[0].x() - p.angular_velocity[0].y() * p.position[0].z();
            if (std::abs(slip) > slip_judged && f_stl.z() > 0.0 && f_stl.x() * slip > 0.0)
                out.worst_friction_along_slip = std::max(
                    out.worst_friction_along_slip, std::abs(f_stl.x()) / (friction * f_stl.z()));
        }
        touched = touched || overlap > 0.0;
        if (touched && overlap <= 0.0 && radius - wall.particles().position[0].z() <= 0.0)
        {
            const auto& q = wall.particles();
            out.stl = {p.velocity[0].x(), p.velocity[0].z(), p.angular_velocity[0].y(), 0.0};
            out.wall = {q.velocity[0].x(), q.velocity[0].z(), q.angular_velocity[0].y(), 0.0};
            EXPECT_NEAR(p.velocity[0].y(), 0.0, 1e-12);
            return out;
        }
    }
    ADD_FAILURE() << "the impact did not finish";
    return out;
}

/// STL and wall runs of one impact; the sphere centre starts above (x, y) at R + gap, with
/// velocity (vx, 0, -vn) and spin wy. Checks the lockstep agreement, that the contact stayed
/// inside the grid (half width `patch`), and returns the runs. With `sliding` (gross sliding
/// predicted), the friction direction is judged while the slip exceeds half its initial value.
Measured runImpact(const Impact& c, const std::filesystem::path& stl, double patch, double x,
                   double y, double vx, double vn, double wy, bool sliding,
                   const std::string& label)
{
    const double dt = 0.01 * c.rayleighStep();
    const Vec3 pos(x, y, c.radius + kGap), vel(vx, 0.0, -vn);
    const auto stl_deck =
        stalkdem::deck::parseDeck(deckText(c, dt, pos, vel, wy, stl.string()), "stl-" + label);
    const auto wall_deck =
        stalkdem::deck::parseDeck(deckText(c, dt, pos, vel, wy, ""), "wall-" + label);
    const double speed = std::hypot(vx, vn), spin_scale = std::max(std::abs(wy), speed / c.radius);
    const double slip_judged = sliding ? 0.5 * std::abs(vx - wy * c.radius) : INFINITY;
    const Measured m = runPair(stl_deck, wall_deck, c.radius, c.friction, slip_judged);
    // The test's own geometry: the contact point must stay well inside the grid.
    EXPECT_LT(m.max_lateral, 0.8 * patch) << label;
    // One contact at all times, and the analytic plane's result (1e-9 relative).
    EXPECT_EQ(m.max_contacts, 1u) << label;
    EXPECT_FALSE(m.contact_missing) << label;
    EXPECT_LE(m.max_force_diff, kLockstepTolerance * m.f_max) << label;
    EXPECT_NEAR(m.stl.vx, m.wall.vx, kLockstepTolerance * speed) << label;
    EXPECT_NEAR(m.stl.vz, m.wall.vz, kLockstepTolerance * speed) << label;
    EXPECT_NEAR(m.stl.wy, m.wall.wy, kLockstepTolerance * spin_scale) << label;
    std::cout << fmt::format("  {:38s} STL vs wall: |dF| {:.1e} of F_max, |dv| {:.1e}, |dw| "
                             "{:.1e} (relative); contact within {:.0f} % of the grid\n",
                             label, m.max_force_diff / m.f_max,
                             std::hypot(m.stl.vx - m.wall.vx, m.stl.vz - m.wall.vz) / speed,
                             std::abs(m.stl.wy - m.wall.wy) / spin_scale,
                             100.0 * m.max_lateral / patch);
    return m;
}

// ---------------------------------------------------------------------------------------------
// Chung & Ooi test 4

constexpr Impact kTest4{kAlOxide, kAlAlloy33, 2.5e-3, 1.0, 0.092};
constexpr double kTest4Speed = 3.9; ///< m/s
constexpr FineGrid kGrid4{10, 40e-6};

TEST(ChungOoiTest4Stl, ModelOdeIsConverged)
{
    // The reference must be far more accurate than the 1 % it judges: doubling its steps may
    // change the rebound by at most 1e-6 of the incoming scale.
    for (double deg : {10.0, 25.0, 60.0})
    {
        const double th = deg * std::numbers::pi / 180.0;
        const double vt = kTest4Speed * std::sin(th), vn = kTest4Speed * std::cos(th);
        const Outcome a = modelOde(kTest4, vt, -vn, 0.0, 100000);
        const Outcome b = modelOde(kTest4, vt, -vn, 0.0, 200000);
        EXPECT_NEAR(a.vx, b.vx, 1e-6 * vt) << deg;
        EXPECT_NEAR(a.vz, b.vz, 1e-6 * vn) << deg;
        EXPECT_NEAR(a.wy, b.wy, 1e-6 * vt / kTest4.radius) << deg;
    }
    // Elastic normal impact: e_n = 1 and J_n^+ = 2 m v_n (1e-6).
    const Outcome n = modelOde(kTest4, 0.0, -1.0, 0.0, 200000);
    EXPECT_NEAR(n.vz, 1.0, 1e-6);
    EXPECT_NEAR(n.jn_plus, 2.0 * kTest4.mass(), 1e-6 * kTest4.mass());
}

TEST(ChungOoiTest4Stl, ObliqueImpactOnStlPlane)
{
    const Impact& c = kTest4;
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    const auto stl = stalkdem::test::writeAsciiStl(
        dir / "grid.stl", stalkdem::test::squareGrid(kGrid4.n, kGrid4.h, kGrid4.x0(), kGrid4.x0()));
    const double mu = c.friction, m = c.mass(), r = c.radius;
    std::cout << "CHUNG-OOI TEST 4 ON AN STL PLANE (|v| = 3.9 m/s, e = 1, mu = 0.092)\n";
    for (double deg : {5.0, 10.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 80.0})
    {
        SCOPED_TRACE(fmt::format("theta = {} deg", deg));
        const double th = deg * std::numbers::pi / 180.0;
        const double vt = kTest4Speed * std::sin(th), vn = kTest4Speed * std::cos(th);
        const Outcome ode = modelOde(c, vt, -vn, 0.0, 200000);
        const bool sliding = std::tan(th) > 3.5 * mu * (1.0 + c.restitution);
        // The contact's middle at the grid's central vertex: the contact starts half a
        // contact time of travel before it (plus the travel across the initial gap).
        const double travel = vt * (kGap / vn + 0.5 * c.contactTime(vn));
        const double centre = kGrid4.line(kGrid4.n / 2);
        struct Placement
        {
            const char* name;
            double y;
        };
        for (const Placement& pl : {Placement{"along an edge", centre},
                                    Placement{"across edges", centre + 0.37 * kGrid4.h}})
        {
            const std::string label = fmt::format("theta {:2.0f} deg, {}", deg, pl.name);
            const Measured got = runImpact(c, stl, 0.5 * kGrid4.n * kGrid4.h, centre - travel, pl.y,
                                           vt, vn, 0.0, sliding, label);
            const double et = got.stl.vx / vt, en = got.stl.vz / vn;
            std::cout << fmt::format(
                "  theta {:4.1f} deg {:13s} {:8s}: e_n {:.6f} (ODE {:.6f}); e_t {:+.5f} (ODE "
                "{:+.5f}, diff {:+.1e} v_t); omega' R / v_t {:.5f} (ODE {:.5f}, diff {:+.1e})",
                deg, pl.name, sliding ? "sliding" : "sticking", en, ode.vz / vn, et, ode.vx / vt,
                (got.stl.vx - ode.vx) / vt, got.stl.wy * r / vt, ode.wy * r / vt,
                (got.stl.wy - ode.wy) * r / vt);
            // Against the model ODE, every angle: 1 % of the incoming scale.
            EXPECT_NEAR(en, ode.vz / vn, 1e-3);
            EXPECT_NEAR(got.stl.vx, ode.vx, 0.01 * vt);
            EXPECT_NEAR(got.stl.wy, ode.wy, 0.01 * vt / r);
            // In gross sliding the friction force opposes the slip of the contact point.
            EXPECT_EQ(got.worst_friction_along_slip, 0.0);
            if (sliding)
            {
                // Rigid-body theory with J_n^+ = (1 + e_m) m v_n from the measured e_m (1 %).
                const double j = (1.0 + en) * m * vn;
                const double vt_rb = vt - mu * j / m, w_rb = 2.5 * mu * j / (m * r);
                std::cout << fmt::format("; rigid body: e_t {:.5f} (error {:+.2e}), omega' "
                                         "{:.2f} rad/s (error {:+.2e}); guide e_t {:.4f}\n",
                                         vt_rb / vt, got.stl.vx / vt_rb - 1.0, w_rb,
                                         got.stl.wy / w_rb - 1.0,
                                         1.0 - mu * (1.0 + c.restitution) / std::tan(th));
                EXPECT_NEAR(got.stl.vx, vt_rb, 0.01 * vt_rb);
                EXPECT_NEAR(got.stl.wy, w_rb, 0.01 * w_rb);
                // The ODE itself agrees with rigid-body theory in this regime (1 %).
                EXPECT_NEAR(ode.vx, vt_rb, 0.01 * vt_rb);
                EXPECT_NEAR(ode.wy, w_rb, 0.01 * w_rb);
            }
            else
                std::cout << fmt::format("; rigid-body rolling would give e_t = 5/7 = {:.4f}\n",
                                         5.0 / 7.0);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Chung & Ooi test 6

constexpr double kTest6Speed = 0.2; ///< m/s, normal
constexpr FineGrid kGrid6{6, 2e-3};

/// Test 6 impact: sphere of `sphere` on a rigid plane (1000 E, same nu), R = 0.1 m, mu = 0.4.
Impact test6(const Material& sphere, double restitution)
{
    const Material rigid{"rigid", 1000.0 * sphere.youngs, sphere.poisson, 7800.0};
    return {sphere, rigid, 0.1, restitution, 0.4};
}

struct SpinResult
{
    double ratio;
    bool sliding;
    Measured got;
    Outcome ode;  ///< model ODE (e = 1 only)
    double vt_rb; ///< rigid-body v_t' (sliding regime)
    double w_rb;  ///< rigid-body omega' (sliding regime)
};

/// Runs test 6 for R omega_0 / v_n in `ratios`, at two placements (a vertex, a face) each.
std::vector<SpinResult> runTest6(const Material& sphere, double restitution,
                                 const std::vector<double>& ratios)
{
    const Impact c = test6(sphere, restitution);
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    const auto stl = stalkdem::test::writeAsciiStl(
        dir / "grid.stl", stalkdem::test::squareGrid(kGrid6.n, kGrid6.h, kGrid6.x0(), kGrid6.x0()));
    const double mu = c.friction, m = c.mass(), r = c.radius, vn = kTest6Speed;
    // Impulse of the repulsive normal force from the model ODE without spin (the normal motion
    // does not depend on the tangential one).
    const Outcome normal = modelOde(c, 0.0, -vn, 0.0, 200000);
    const double jn = normal.jn_plus;
    std::cout << fmt::format("CHUNG-OOI TEST 6 ON AN STL PLANE ({}, v_n = 0.2 m/s, e = {}, mu = "
                             "0.4): ODE e_n = {:.5f}, J_n^+ / (m v_n) = {:.5f} (1 + e = {}); "
                             "gross sliding for R omega_0 / v_n > {:.4f}\n",
                             sphere.name, restitution, normal.vz / vn, jn / (m * vn),
                             1.0 + restitution, 3.5 * mu * jn / (m * vn));
    std::vector<SpinResult> out;
    for (double ratio : ratios) // V_st / V_n = R omega_0 / v_n
    {
        const double w0 = ratio * vn / r;
        SpinResult res{ratio, r * w0 > 3.5 * mu * jn / m, {}, {}, 0.0, 0.0};
        if (restitution >= 1.0)
            res.ode = modelOde(c, 0.0, -vn, w0, 200000);
        // Sliding: friction opposes the backward slip -omega_0 R of the contact point.
        res.vt_rb = mu * jn / m;
        res.w_rb = w0 - 2.5 * mu * jn / (m * r);
        const double centre = kGrid6.line(kGrid6.n / 2);
        struct Placement
        {
            const char* name;
            double x, y;
        };
        for (const Placement& pl :
             {Placement{"on a vertex", centre, centre},
              Placement{"across an edge", centre - 2e-6, centre + 0.23 * kGrid6.h}})
        {
            const std::string label =
                fmt::format("{} e {} R w0/vn {:.1f}, {}", sphere.name, restitution, ratio, pl.name);
            res.got = runImpact(c, stl, 0.5 * kGrid6.n * kGrid6.h, pl.x, pl.y, 0.0, vn, w0,
                                res.sliding, label);
            const Outcome& g = res.got.stl;
            const double vs = r * w0; // initial surface speed, the scale of v_t'
            std::string line = fmt::format("  R w0/vn {:3.1f} {:14s} {:8s}: e_n {:.5f}; v_t'/(R "
                                           "w0) {:.5f}; w'/w0 {:.5f}",
                                           ratio, pl.name, res.sliding ? "sliding" : "sticking",
                                           g.vz / vn, g.vx / vs, g.wy / w0);
            if (restitution >= 1.0)
                line += fmt::format(" | ODE {:.5f}, {:.5f} (diff {:+.1e}, {:+.1e})",
                                    res.ode.vx / vs, res.ode.wy / w0, (g.vx - res.ode.vx) / vs,
                                    (g.wy - res.ode.wy) / w0);
            if (res.sliding)
                line +=
                    fmt::format(" | rigid body v_t' {:.5f} m/s (error {:+.2e}), w' {:.4f} "
                                "rad/s (error {:+.2e})",
                                res.vt_rb, g.vx / res.vt_rb - 1.0, res.w_rb, g.wy / res.w_rb - 1.0);
            else
                line += fmt::format(" | rigid-body rolling: 2/7 = {:.4f}", 2.0 / 7.0);
            if (res.got.worst_friction_along_slip > 0.0)
                line += fmt::format(" | FRICTION ALONG THE SLIP, up to {:.3f} mu F_n",
                                    res.got.worst_friction_along_slip);
            std::cout << line << "\n";
            out.push_back(res);
        }
    }
    return out;
}

/// Elastic variant (e = 1): every spin against the model ODE, gross sliding against rigid-body
/// theory; tolerances of the header.
void checkElasticTest6(const Material& sphere)
{
    const double vn = kTest6Speed, r = 0.1;
    for (const SpinResult& s : runTest6(sphere, 1.0, {0.5, 1.0, 2.0, 4.0, 6.0, 8.0}))
    {
        SCOPED_TRACE(fmt::format("R omega0 / vn = {}", s.ratio));
        const double w0 = s.ratio * vn / r, vs = r * w0;
        EXPECT_NEAR(s.got.stl.vz / vn, s.ode.vz / vn, 1e-3);
        EXPECT_NEAR(s.got.stl.vx, s.ode.vx, 0.01 * vs);
        EXPECT_NEAR(s.got.stl.wy, s.ode.wy, 0.01 * w0);
        if (s.sliding)
        {
            EXPECT_NEAR(s.got.stl.vx, s.vt_rb, 0.01 * s.vt_rb);
            EXPECT_NEAR(s.got.stl.wy, s.w_rb, 0.01 * s.w_rb);
            EXPECT_NEAR(s.ode.vx, s.vt_rb, 0.01 * s.vt_rb);
            EXPECT_NEAR(s.ode.wy, s.w_rb, 0.01 * s.w_rb);
            EXPECT_EQ(s.got.worst_friction_along_slip, 0.0);
        }
    }
}

TEST(ChungOoiTest6Stl, ModelOdeIsConverged)
{
    for (const Material& m : {kAlAlloy33, kNylon})
        for (double ratio : {0.5, 2.0, 8.0})
        {
            const Impact c = test6(m, 1.0);
            const double w0 = ratio * kTest6Speed / c.radius;
            const Outcome a = modelOde(c, 0.0, -kTest6Speed, w0, 100000);
            const Outcome b = modelOde(c, 0.0, -kTest6Speed, w0, 200000);
            EXPECT_NEAR(a.vx, b.vx, 1e-6 * c.radius * w0) << m.name << " " << ratio;
            EXPECT_NEAR(a.wy, b.wy, 1e-6 * w0) << m.name << " " << ratio;
        }
}

TEST(ChungOoiTest6Stl, ElasticAluminiumAlloySpinningSphereOnStlPlane)
{
    checkElasticTest6(kAlAlloy33);
}

TEST(ChungOoiTest6Stl, ElasticNylonSpinningSphereOnStlPlane)
{
    checkElasticTest6(kNylon);
}

/// Chung & Ooi's own e = 0.5. In gross sliding the friction is mu max(F_n, 0) at every step,
/// so rigid-body theory with the repulsive impulse J_n^+ holds whatever the damping (1 %), and
/// the friction force must oppose the slip.
///
/// Guards a fixed bug: with tangential damping (e < 1) the Hertz-Mindlin kernel's former Coulomb
/// reset (as LIGGGHTS) stored the
/// spring as disp = ratio (disp + c_t v_t / S_t) - c_t v_t / S_t. At contact onset c_t |v_t| >
/// mu F_n, so the stored spring points the wrong way, and since S_t ~ delta^(1/2) grows faster
/// than c_t ~ delta^(1/4), at the next steps the spring term outgrows the damping term: the
/// friction force reverses and points along the slip (up to the full mu F_n), for about the
/// first 5-10 % of the contact. Measured: v_t' 10-16 % below rigid-body theory, omega' 2-17 %
/// above it, for aluminium and nylon at R omega_0 / v_n = 3, 5, 8 (the same on the analytic
/// [[walls]] plane, and in particle-particle contacts, which share the kernel). The stored
/// c_t v_t / S_t ~ delta^(-1/4) also makes the stick-phase result depend on the overlap at the
/// first contact step, i.e. on dt (no convergence at R omega_0 / v_n = 0.5).
void checkDampedTest6(const Material& sphere)
{
    const double vn = kTest6Speed;
    for (const SpinResult& s : runTest6(sphere, 0.5, {0.5, 1.0, 1.5, 3.0, 5.0, 8.0}))
    {
        if (!s.sliding)
            continue; // no model-independent reference (see checkDampedTest6's comment)
        SCOPED_TRACE(fmt::format("R omega0 / vn = {}", s.ratio));
        EXPECT_NEAR(s.got.stl.vz / vn, 0.5, 1e-3);
        EXPECT_NEAR(s.got.stl.vx, s.vt_rb, 0.01 * s.vt_rb);
        EXPECT_NEAR(s.got.stl.wy, s.w_rb, 0.01 * s.w_rb);
        EXPECT_EQ(s.got.worst_friction_along_slip, 0.0);
    }
}

TEST(ChungOoiTest6Stl, DampedAluminiumAlloySlidingMatchesRigidBodyTheory)
{
    checkDampedTest6(kAlAlloy33);
}

TEST(ChungOoiTest6Stl, DampedNylonSlidingMatchesRigidBodyTheory)
{
    checkDampedTest6(kNylon);
}

} // namespace
