/// \file
/// Chung & Ooi (2011) benchmark test 2 (Granular Matter 13, 643-656) with the plane given as an
/// STL mesh ([[bodies]]): elastic normal impact of a sphere, R = 0.1 m, v = 0.2 m/s, on a rigid
/// plane, frictionless, for aluminium alloy (E = 70 GPa, nu = 0.30, rho = 2699 kg/m^3) and
/// magnesium alloy (40 GPa, 0.35, 1800). Parameters from the gap-methods guide, sec. 4.1; the
/// plane is "1000x stiffer" (E_wall = 1000 E_sphere, same nu), as the guide's table says.
///
/// The impact point is placed (a) inside a triangle, (b) on an edge shared by two triangles (a
/// grid line and a square's diagonal), (c) on a vertex shared by 4, 6, 8 triangles (grids) and
/// 7 triangles (an irregular fan), with the plane flat (z = 0) and tilted by the deck's
/// rotate_axis / rotate_deg (37 deg about (1, 2, 3)). A flat triangulated surface must act as
/// the plane: exactly one contact at all times, and the trajectory of an analytic [[walls]]
/// plane run in lockstep (difference <= 1e-9 of the peak force at every step, and of the peak
/// overlap in position). The impacts on
/// vertices of the tilted plane are a separate test, which fails because of a library bug (see
/// TiltedPlaneVerticesKeepTheirContact).
///
/// Reference: Hertz theory (Johnson, Contact Mechanics 1985, sec. 11.4), elastic (e = 1):
///   delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5),  F_max = 4/3 E* sqrt(R*) delta_max^(3/2)
///   t_c = 2.86827 (m*^2 / (E*^2 R* v))^(1/5),  with R* = R, m* = m (the plane does not move),
///   1/E* = (1 - nu_s^2)/E_s + (1 - nu_w^2)/E_w.
/// Tolerance 0.5 % on each quantity (the brief). Time step 1 % of the Rayleigh step (Chung &
/// Ooi / Yade protocol), about 680 steps per contact.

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
using stalkdem::test::Diagonals;
using stalkdem::test::Triangle;

struct Material
{
    const char* name;
    double youngs; ///< Pa
    double poisson;
    double density; ///< kg/m^3
};

// Chung & Ooi (2011) test 2 (guide sec. 4.1).
constexpr Material kAluminium{"al_alloy", 7.0e10, 0.30, 2699.0};
constexpr Material kMagnesium{"mg_alloy", 4.0e10, 0.35, 1800.0};
constexpr double kWallStiffness = 1000.0;   ///< E_wall / E_sphere ("1000x stiffer")
constexpr double kRadius = 0.10;            ///< m
constexpr double kSpeed = 0.2;              ///< m/s
constexpr double kGap = 1e-6;               ///< m, surface gap at t = 0
constexpr double kTolerance = 5e-3;         ///< relative, vs Hertz
constexpr double kLockstepTolerance = 1e-9; ///< relative, STL vs analytic wall

struct Hertz
{
    double delta_max, f_max, t_c;
};

/// 2 (15/16)^(2/5) (2/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10) = 2.86827 (Johnson 1985, 11.4).
double contactTimeCoefficient()
{
    return 2.0 * std::pow(15.0 / 16.0, 0.4) * 0.4 * std::tgamma(0.4) * std::tgamma(0.5) /
           std::tgamma(0.9);
}

double effectiveYoungs(const Material& m)
{
    const double wall_e = kWallStiffness * m.youngs;
    return 1.0 /
           ((1.0 - m.poisson * m.poisson) / m.youngs + (1.0 - m.poisson * m.poisson) / wall_e);
}

double sphereMass(const Material& m)
{
    return m.density * 4.0 / 3.0 * std::numbers::pi * std::pow(kRadius, 3);
}

/// Hertz theory, sphere on a plane that does not move (header).
Hertz hertz(const Material& m, double e_star)
{
    const double mass = sphereMass(m);
    Hertz h;
    h.delta_max =
        std::pow(15.0 * mass * kSpeed * kSpeed / (16.0 * e_star * std::sqrt(kRadius)), 0.4);
    h.f_max = 4.0 / 3.0 * e_star * std::sqrt(kRadius) * std::pow(h.delta_max, 1.5);
    h.t_c = contactTimeCoefficient() *
            std::pow(mass * mass / (e_star * e_star * kRadius * kSpeed), 0.2);
    return h;
}

/// Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (Ning & Thornton; Li et al. 2005).
double rayleighStep(const Material& m)
{
    const double shear = m.youngs / (2.0 * (1.0 + m.poisson));
    return std::numbers::pi * kRadius * std::sqrt(m.density / shear) /
           (0.1631 * m.poisson + 0.8766);
}

/// Plane orientation: the mesh is written in z = 0 and turned by the deck's rotate_axis /
/// rotate_deg (a rotation about an axis through the origin); the analytic wall gets the
/// turned normal. Flat: no rotation; tilted: 37 deg about (1, 2, 3), so that no coordinate
/// of the contact is exact and the STL/wall comparison sees round-off.
struct Orientation
{
    const char* name;
    Vec3 axis;
    double deg;
    Eigen::Matrix3d rotation() const
    {
        return Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized())
            .toRotationMatrix();
    }
};
const Orientation kFlat{"flat", Vec3::UnitZ(), 0.0};
const Orientation kTilted{"tilted", Vec3(1.0, 2.0, 3.0), 37.0};

/// Deck of the impact above the plane point (x, y, 0) (mesh frame): the plane is the STL `stl`
/// ([[bodies]]), or an analytic [[walls]] plane when `stl` is empty.
std::string deckText(const Material& m, double dt, double x, double y, const Orientation& o,
                     const std::string& stl)
{
    const Eigen::Matrix3d rot = o.rotation();
    const Vec3 n = rot * Vec3::UnitZ();
    const Vec3 pos = rot * Vec3(x, y, kRadius + kGap), vel = -kSpeed * n;
    std::string text =
        fmt::format(R"(
[simulation]
dt = {dt:.17g}
duration = 1e-2

[[materials]]
name = "{name}"
youngs_modulus = {E:.17g}
poisson_ratio = {nu:.17g}
density = {rho:.17g}

[[materials]]
name = "rigid"
youngs_modulus = {Ew:.17g}
poisson_ratio = {nu:.17g}
density = 7800.0

[[interactions]]
materials = ["{name}", "{name}"]
restitution = 1.0
friction = 0.0

[[interactions]]
materials = ["{name}", "rigid"]
restitution = 1.0
friction = 0.0

[[particle]]
material = "{name}"
radius = {r:.17g}
position = [{x:.17g}, {y:.17g}, {z:.17g}]
velocity = [{vx:.17g}, {vy:.17g}, {vz:.17g}]
)",
                    fmt::arg("dt", dt), fmt::arg("name", m.name), fmt::arg("E", m.youngs),
                    fmt::arg("nu", m.poisson), fmt::arg("rho", m.density),
                    fmt::arg("Ew", kWallStiffness * m.youngs), fmt::arg("r", kRadius),
                    fmt::arg("x", pos.x()), fmt::arg("y", pos.y()), fmt::arg("z", pos.z()),
                    fmt::arg("vx", vel.x()), fmt::arg("vy", vel.y()), fmt::arg("vz", vel.z()));
    if (stl.empty())
        text += fmt::format(R"(
[[walls]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [{:.17g}, {:.17g}, {:.17g}]
material = "rigid"
)",
                            n.x(), n.y(), n.z());
    else
        text += fmt::format(R"(
[[bodies]]
name = "plane"
material = "rigid"
[[bodies.meshes]]
file = "{}"
rotate_axis = [{:.17g}, {:.17g}, {:.17g}]
rotate_deg = {:.17g}
)",
                            stl, o.axis.x(), o.axis.y(), o.axis.z(), o.deg);
    return text;
}

/// One impact location: a mesh and the point of the plane z = 0 below the sphere centre.
struct Case
{
    std::string name;
    std::vector<Triangle> mesh;
    double x, y;
};

/// Grid lines of the 3 x 3 grids below: x0 + i h, exactly as squareGrid computes them, so a
/// sphere placed at these coordinates sits on the mesh's vertices and edges to the last bit.
constexpr double kX0 = -0.15, kH = 0.1;
double gridLine(int i)
{
    return kX0 + i * kH;
}

std::vector<Case> cases()
{
    using stalkdem::test::fan;
    using stalkdem::test::squareGrid;
    const auto parallel = squareGrid(3, kH, kX0, kX0, Diagonals::kParallel);
    const auto jack = squareGrid(3, kH, kX0, kX0, Diagonals::kUnionJack);
    // Interior vertex (1, 1) of the union-jack grid has (1 + 1) even: 8 triangles; (2, 1): 4.
    // Irregular fan of 7 triangles around a vertex off the origin.
    const Vec3 c(0.0123, -0.0077, 0.0);
    const auto fan7 =
        fan(c, {0.1, 0.9, 1.7, 2.9, 3.6, 4.6, 5.5}, {0.30, 0.25, 0.35, 0.28, 0.31, 0.26, 0.33});
    return {
        {"face", parallel, 0.021, -0.013},
        {"grid_edge", parallel, gridLine(2), 0.013},
        {"diagonal_edge", parallel, 0.013, 0.013},
        {"vertex6", parallel, gridLine(1), gridLine(2)},
        {"vertex8", jack, gridLine(1), gridLine(1)},
        {"vertex4", jack, gridLine(2), gridLine(1)},
        {"fan_vertex7", fan7, c.x(), c.y()},
    };
}

struct Measured
{
    double delta_max = 0, f_max = 0, t_c = 0, rebound = 0;
    double max_force_diff = 0, max_z_diff = 0; ///< vs the wall run: force, position (absolute)
    std::size_t max_contacts = 0;
    bool contact_missing = false; ///< overlap > 0 but no body contact
};

/// Runs the STL and the wall decks in lockstep until the sphere has left the plane. Overlap
/// R - x . n (plane through the origin with normal n, fixed); force = normal force of the
/// particle on the plane body. Contact duration: the two zero crossings of the overlap, by
/// linear interpolation.
Measured runImpact(const stalkdem::deck::Deck& stl_deck, const stalkdem::deck::Deck& wall_deck,
                   const Vec3& n, std::int64_t max_steps)
{
    stalkdem::Simulation sim(stl_deck.setup), wall(wall_deck.setup);
    EXPECT_EQ(sim.bodies().size(), 1u);
    Measured out;
    const auto height = [&](const stalkdem::Simulation& s)
    { return s.particles().position[0].dot(n); };
    double t_prev = 0.0, o_prev = kRadius - height(sim);
    double t_start = NAN;
    for (std::int64_t s = 0; s < max_steps; ++s)
    {
        sim.step();
        wall.step();
        const double t = sim.time();
        const double overlap = kRadius - height(sim);
        const double force = -sim.bodies().report(0).force.dot(n);
        const double wall_force = wall.wallForce(0).dot(n);
        out.max_force_diff = std::max(out.max_force_diff, std::abs(force - wall_force));
        out.max_z_diff = std::max(
            out.max_z_diff, (sim.particles().position[0] - wall.particles().position[0]).norm());
        out.max_contacts = std::max(out.max_contacts, sim.bodyContacts());
        out.contact_missing = out.contact_missing || (overlap > 0.0 && sim.bodyContacts() != 1);
        out.delta_max = std::max(out.delta_max, overlap);
        out.f_max = std::max(out.f_max, force);
        if (o_prev <= 0.0 && overlap > 0.0)
            t_start = t_prev + (0.0 - o_prev) * (t - t_prev) / (overlap - o_prev);
        if (std::isfinite(t_start) && o_prev > 0.0 && overlap <= 0.0)
        {
            const double t_end = t_prev + (0.0 - o_prev) * (t - t_prev) / (overlap - o_prev);
            out.t_c = t_end - t_start;
            out.rebound = sim.particles().velocity[0].dot(n) / kSpeed;
            return out;
        }
        t_prev = t;
        o_prev = overlap;
    }
    ADD_FAILURE() << "the contact did not end within " << max_steps << " steps";
    return out;
}

/// Which placements a test runs: all but the tilted vertices, or only the tilted vertices.
enum class Subset
{
    kAllButTiltedVertices,
    kTiltedVertices,
};

void checkMaterial(const Material& m, Subset subset)
{
    const double dt = 0.01 * rayleighStep(m);
    const Hertz h = hertz(m, effectiveYoungs(m));
    const stalkdem::test::ScopedTempDir tmp;
    const std::filesystem::path& dir = tmp.path();
    const std::int64_t max_steps = std::llround(3.0 * h.t_c / dt) + 1000;
    for (const Orientation& o : {kFlat, kTilted})
        for (const Case& c : cases())
        {
            const bool tilted_vertex = o.deg != 0.0 && c.name.find("vertex") != std::string::npos;
            if (tilted_vertex != (subset == Subset::kTiltedVertices))
                continue;
            const std::string label = fmt::format("{} {}", o.name, c.name);
            SCOPED_TRACE(label);
            const auto stl = stalkdem::test::writeAsciiStl(dir / (c.name + ".stl"), c.mesh);
            const auto stl_deck = stalkdem::deck::parseDeck(
                deckText(m, dt, c.x, c.y, o, stl.string()), "stl-plane-" + c.name);
            const auto wall_deck =
                stalkdem::deck::parseDeck(deckText(m, dt, c.x, c.y, o, ""), "wall-plane-" + c.name);
            ASSERT_EQ(stl_deck.setup.bodies.size(), 1u);
            ASSERT_EQ(stl_deck.setup.bodies[0].mesh.faces.size(), c.mesh.size());
            const Measured got =
                runImpact(stl_deck, wall_deck, o.rotation() * Vec3::UnitZ(), max_steps);
            const double err_d = got.delta_max / h.delta_max - 1.0;
            const double err_f = got.f_max / h.f_max - 1.0;
            const double err_t = got.t_c / h.t_c - 1.0;
            std::cout << fmt::format(
                "CHUNG-OOI TEST 2 STL {:8s} {:20s}: delta_max {:+.3e}, F_max {:+.3e}, t_c {:+.3e} "
                "(vs Hertz); e = {:.6f}; max contacts {}; vs wall: |dF| {:.2e} of F_max, |dx| "
                "{:.2e} of delta_max\n",
                m.name, label, err_d, err_f, err_t, got.rebound, got.max_contacts,
                got.max_force_diff / h.f_max, got.max_z_diff / h.delta_max);
            // Tolerance 0.5 % relative on each quantity (the brief).
            EXPECT_NEAR(got.delta_max, h.delta_max, kTolerance * h.delta_max);
            EXPECT_NEAR(got.f_max, h.f_max, kTolerance * h.f_max);
            EXPECT_NEAR(got.t_c, h.t_c, kTolerance * h.t_c);
            EXPECT_NEAR(got.rebound, 1.0, kTolerance); // elastic
            // One contact wherever the sphere sits on the flat mesh.
            EXPECT_EQ(got.max_contacts, 1u);
            EXPECT_FALSE(got.contact_missing);
            // The flat mesh is the analytic plane (1e-9 relative, the brief).
            EXPECT_LE(got.max_force_diff, kLockstepTolerance * h.f_max);
            EXPECT_LE(got.max_z_diff, kLockstepTolerance * h.delta_max);
        }
}

TEST(ChungOoiTest2Stl, HertzTheoryValuesAreThePublishedOnes)
{
    // Guard on the formulas: the guide's tabulated Hertz values for test 2 (rigid plane) are
    // Al 49.7 um, 11.37 kN, 732 us; Mg 52.1 um, 7.23 kN, 767 us. The 1000x stiffer wall moves
    // them by < 0.1 %; 0.3 % covers that and the printed digits.
    const Hertz a = hertz(kAluminium, effectiveYoungs(kAluminium));
    const Hertz g = hertz(kMagnesium, effectiveYoungs(kMagnesium));
    EXPECT_NEAR(a.delta_max, 49.7e-6, 0.003 * 49.7e-6);
    EXPECT_NEAR(a.f_max, 11.37e3, 0.003 * 11.37e3);
    EXPECT_NEAR(a.t_c, 732e-6, 0.003 * 732e-6);
    EXPECT_NEAR(g.delta_max, 52.1e-6, 0.003 * 52.1e-6);
    EXPECT_NEAR(g.f_max, 7.23e3, 0.003 * 7.23e3);
    EXPECT_NEAR(g.t_c, 767e-6, 0.003 * 767e-6);
}

TEST(ChungOoiTest2Stl, AluminiumAlloyOnStlPlaneMatchesHertz)
{
    checkMaterial(kAluminium, Subset::kAllButTiltedVertices);
}

TEST(ChungOoiTest2Stl, MagnesiumAlloyOnStlPlaneMatchesHertz)
{
    checkMaterial(kMagnesium, Subset::kAllButTiltedVertices);
}

/// The impacts on a vertex of the tilted plane.
///
/// LIBRARY BUG (reported to the lead, 2026-12-13; this test is expected to pass once it is
/// fixed): mesh::findSurfaceContacts can return no contact for a sphere whose centre lies on
/// (within round-off of) the normal through a vertex of a flat mesh that is not axis-aligned.
/// Round-off makes some of the vertex's triangles report their closest point as the vertex and
/// others as a point of an edge (the same point to 1e-17 m); the rule "a vertex or edge point
/// counts only when every triangle around it reports it" then drops both, and the contact
/// vanishes for that step. Measured here: one or a few steps per impact without a contact at
/// the 4-, 6- and 8-triangle vertices (force error up to 97 % of F_max at such a step); for
/// magnesium on the 8-triangle vertex e = 0.9928 and t_c +0.6 %, on the 4-triangle vertex
/// F_max +0.9 % and e = 1.0073, outside the 0.5 % tolerance. The 7-triangle fan passes by chance.
TEST(ChungOoiTest2Stl, TiltedPlaneVerticesKeepTheirContact)
{
    checkMaterial(kAluminium, Subset::kTiltedVertices);
    checkMaterial(kMagnesium, Subset::kTiltedVertices);
}

/// The plane as body 66 of 70 (the other 69 small triangles far above it): a particle is
/// visited only for the bodies it may touch (BodyContacts::forEachNearBody, one bit per body,
/// bodies 63 and up sharing the last one), which must give the one-body run's trajectory and
/// plane load to the last bit at every step.
TEST(ChungOoiTest2Stl, PlaneAmongSeventyBodiesGivesTheSameBits)
{
    const Material& m = kAluminium;
    const double dt = 0.01 * rayleighStep(m);
    const stalkdem::test::ScopedTempDir tmp;
    const auto plane = stalkdem::test::writeAsciiStl(
        tmp.path() / "plane.stl",
        stalkdem::test::squareGrid(3, kH, kX0, kX0, Diagonals::kParallel));
    const auto decoy = stalkdem::test::writeAsciiStl(
        tmp.path() / "decoy.stl",
        {Triangle{Vec3(0.0, 0.0, 5.0), Vec3(0.1, 0.0, 5.0), Vec3(0.0, 0.1, 5.0)}});
    const std::string one = deckText(m, dt, 0.021, -0.013, kFlat, plane.string());
    std::string many = deckText(m, dt, 0.021, -0.013, kFlat, "");
    many = many.substr(0, many.find("[[walls]]"));
    constexpr int kBodies = 70, kPlaneIndex = 66;
    for (int b = 0; b < kBodies; ++b)
        many += fmt::format(
            "\n[[bodies]]\nname = \"b{}\"\nmaterial = \"rigid\"\n[[bodies.meshes]]\n"
            "file = \"{}\"\ntranslate = [0.0, 0.0, {:.17g}]\n",
            b, (b == kPlaneIndex ? plane : decoy).string(), b == kPlaneIndex ? 0.0 : 0.5 * b);
    stalkdem::Simulation ref(stalkdem::deck::parseDeck(one, "one-body").setup);
    stalkdem::Simulation sim(stalkdem::deck::parseDeck(many, "seventy-bodies").setup);
    ASSERT_EQ(sim.bodies().size(), static_cast<std::size_t>(kBodies));
    const Hertz h = hertz(m, effectiveYoungs(m));
    const std::int64_t steps = std::llround(2.0 * h.t_c / dt) + 200;
    double f_max = 0.0;
    for (std::int64_t s = 0; s < steps; ++s)
    {
        ref.step();
        sim.step();
        ASSERT_EQ(sim.particles().position[0], ref.particles().position[0]) << "step " << s;
        ASSERT_EQ(sim.bodies().report(kPlaneIndex).force, ref.bodies().report(0).force)
            << "step " << s;
        f_max = std::max(f_max, -sim.bodies().report(kPlaneIndex).force.z());
    }
    EXPECT_NEAR(f_max, h.f_max, kTolerance * h.f_max); // the contact did happen
}

} // namespace
