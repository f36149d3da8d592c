/// \file
/// The effects library through a deck and the full Simulation:
///  - every effect at magnitude 0 gives the baseline run bit for bit (the promise that lets
///    the gap diagnosis switch effects on and off);
///  - a gradient and a node zone give each bond the parameters worked out here from its
///    position on the stalk (internode coordinate and node distance by hand);
///  - moisture scales the stalk particles' contact modulus; the feed speed the [feed] velocity;
///  - air drag: a sphere falling from rest in still air follows v(t) = v_t tanh(g t / v_t),
///    v_t = sqrt(2 m g / (rho C_d pi r^2)) (Newton's quadratic drag, closed form).

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/stalk_tissue_deck.hpp"
#include "support/state_compare.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace
{

using namespace stalkdem;

constexpr double kSigma = 1e6, kKn = 1e10; // Pa, N/m^3 of every material pair in the deck

/// A 60 mm piece across the node at 100 mm of a two-internode stalk, tilted and falling onto
/// a floor: bonds form at t = 0, and contacts and bond loads change every step.
std::string stalkDeck(const std::string& effects)
{
    std::string s = R"([simulation]
dt = 2e-7
steps = 1
gravity = [0, 0, -9.81]
skin = "0.4 mm"

[[walls]]
type = "plane"
point = [0, 0, "-32 mm"]
normal = [0, 0, 1]
material = "lower"

)";
    s += test::stalkTissueTables(kKn, kSigma);
    s += R"([bonding]
time = 0
contact_radius = "3 mm"
contact_radius_after = "4 mm"

[[stalk]]
radius = "2 mm"
internode_lengths = ["100 mm", "100 mm"]
long_diameters = ["20 mm", "20 mm"]
short_diameters = ["18 mm", "18 mm"]
lower_skin = "lower"
upper_skin = "upper"
pulp = "pith"
first_upper_internode = 2
cut = ["70 mm", "130 mm"]
origin = [0, 0, "-30 mm"]
axis = [0.2, 0, 1]
velocity = [0, 0, -5]

)";
    return s + effects;
}

Simulation run(const std::string& text, int steps)
{
    Simulation sim(deck::parseDeck(text, "effects.toml").setup);
    for (int i = 0; i < steps; ++i)
        sim.step();
    return sim;
}

TEST(EffectsRun, ZeroMagnitudeGivesTheBaselineBitForBit)
{
    constexpr int kSteps = 1500; // the stalk hits the floor after about 1000 steps
    const Simulation base = run(stalkDeck(""), kSteps);
    ASSERT_GT(base.bonds().size(), 100u);
    double bond_load = 0;
    for (const Vec3& f : base.bonds().normal_force)
        bond_load = std::max(bond_load, f.norm());
    ASSERT_GT(bond_load, 1e-3) << "N: the impact loads the bonds";
    const std::string all_zero = R"(
[[effects]]
type = "gradient"
magnitude = 0
[[effects]]
type = "nodes"
magnitude = 0
[[effects]]
type = "rate"
magnitude = 0
loading_rate = 3
[[effects]]
type = "anisotropy"
magnitude = 0
[[effects]]
type = "weibull"
magnitude = 0
[[effects]]
type = "moisture"
magnitude = 0
[[effects]]
type = "air_drag"
magnitude = 0
)";
    const Simulation zero = run(stalkDeck(all_zero), kSteps);
    test::expectSameDynamics(base.state(), zero.state());
    // ... and a non-zero effect does change the run (the comparison can fail).
    const Simulation drag =
        run(stalkDeck("[[effects]]\ntype = \"air_drag\"\nmagnitude = 100\n"), kSteps);
    EXPECT_FALSE(test::sameBits(base.state().particles.velocity, drag.state().particles.velocity));
}

/// s (m from the root) of a bond's midpoint, and its internode coordinate, by hand for the
/// deck's stalk: origin (0, 0, -30 mm), axis (0.2, 0, 1) normalised, cut from 70 mm.
double sOf(const Vec3& mid)
{
    return 0.070 + (mid - Vec3(0, 0, -0.030)).dot(Vec3(0.2, 0, 1).normalized());
}

TEST(EffectsRun, GradientAndNodeZoneGiveEachBondItsPositionsFactor)
{
    const std::string effects = R"(
[[effects]]
type = "gradient"
magnitude = 0.1
stiffness_ratio = 2
[[effects]]
type = "nodes"
magnitude = -0.25
half_width = "10 mm"
)";
    const Simulation sim = run(stalkDeck(effects), 0);
    const BondStore& b = sim.bonds();
    const ParticleStore& p = sim.particles();
    ASSERT_GT(b.size(), 100u);
    int in_zone = 0;
    for (std::size_t k = 0; k < b.size(); ++k)
    {
        const double s = sOf(0.5 * (p.position[b.a[k]] + p.position[b.b[k]]));
        // Internode 1 spans 0-100 mm, 2 spans 100-200 mm: coordinate 0.5 + s / 0.1; zones
        // split at 1.5 (the node); zone middles 1 (lower: internode 1) and 2 (upper).
        const double c = 0.5 + s / 0.1;
        const double ref = c < 1.5 ? 1.0 : 2.0;
        const bool node = std::abs(s - 0.1) <= 0.010;
        in_zone += node;
        const double fs = std::exp(-0.1 * (c - ref)) * (node ? 0.75 : 1.0);
        const double fk = std::exp(-0.2 * (c - ref)) * (node ? 0.75 : 1.0);
        EXPECT_NEAR(b.sigma_crit[k], kSigma * fs, 1e-9 * kSigma) << "bond " << k;
        EXPECT_NEAR(b.tau_crit[k], kSigma * fs, 1e-9 * kSigma);
        EXPECT_NEAR(b.normal_stiffness[k], kKn * fk, 1e-9 * kKn);
        EXPECT_NEAR(b.shear_stiffness[k], 0.1 * kKn * fk, 1e-9 * kKn);
    }
    EXPECT_GT(in_zone, 20) << "the node zone holds bonds";
}

TEST(EffectsRun, MoistureScalesTheStalksContactModulus)
{
    const Simulation sim =
        run(stalkDeck("[[effects]]\ntype = \"moisture\"\nmagnitude = 0.05\n"), 0);
    for (double e : sim.particles().youngs_modulus)
        EXPECT_DOUBLE_EQ(e, 1e7 * (1 - 2 * 0.05));
    EXPECT_DOUBLE_EQ(sim.bonds().sigma_crit.front(), kSigma * (1 - 4 * 0.05));
}

TEST(EffectsRun, FeedSpeedScalesTheFeedVelocity)
{
    const std::string feed = R"(
[feed]
point = [0, 0, "-45 mm"]
normal = [0, 0, 1]
velocity = [0, 0, -2]
[[effects]]
type = "feed_speed"
magnitude = -0.25
)";
    const Simulation sim = run(stalkDeck(feed), 0);
    EXPECT_DOUBLE_EQ(sim.particles().prescribed_velocity.front().z(), -1.5);
}

TEST(EffectsRun, AirDragGivesTheQuadraticDragFall)
{
    constexpr double kCd = 40, kR = 2e-3, kRho = 500, kAir = 1.204, kG = 9.81, kDt = 1e-5;
    const std::string text = fmt::format(R"([simulation]
dt = {}
steps = 1
gravity = [0, 0, -{}]

[[materials]]
name = "m"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = {}

[[interactions]]
materials = ["m", "m"]
restitution = 0.5
friction = 0.3

[[particle]]
material = "m"
radius = {}
position = [0, 0, 0]

[[effects]]
type = "air_drag"
magnitude = {}
)",
                                         kDt, kG, kRho, kR, kCd);
    Simulation sim(deck::parseDeck(text, "drag.toml").setup);
    const double mass = kRho * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
    const double vt =
        std::sqrt(2 * mass * kG / (kAir * kCd * std::numbers::pi * kR * kR)); // about 0.74 m/s
    for (double t_check : {0.03, 0.1, 0.3})
    {
        while (sim.time() < t_check - 0.5 * kDt)
            sim.step();
        const double expected = -vt * std::tanh(kG * sim.time() / vt);
        // Velocity Verlet with a velocity-dependent force: first order in dt for the drag
        // term (it uses the half-step velocity), well below 1e-3 here.
        EXPECT_NEAR(sim.particles().velocity[0].z(), expected, 1e-3 * vt) << "t = " << t_check;
    }
}

} // namespace
