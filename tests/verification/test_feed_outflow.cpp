/// \file
/// Material entering and leaving: [feed] (feed rollers carry particles rigidly until a release
/// plane), [outflow] (particles past a plane are retired: frozen, inert, counted) and
/// [[planes]] crossing monitors, through a deck and the full Simulation.
/// The reference values are kinematics: a held particle that started at height h above the
/// release plane moves at exactly the feed velocity v and is released at t = h / |v|; a
/// bonded column hanging from held particles keeps moving at v (its sag under gravity,
/// m g / (kn pi R_B^2) = 1.6e-8 m, is far below the tolerances), so it reaches a plane at depth
/// D below the release plane at t = (h + D) / |v|.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/deck_error.hpp"
#include "support/skin_bond_deck.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

namespace
{

using stalkdem::Simulation;

constexpr double kDt = 1e-6;       // s; the bond's critical step is about 4e-5 s
constexpr double kFeed = 1.0;      // m/s, downwards
constexpr double kRadius = 2e-3;   // m
constexpr double kSpacing = 4e-3;  // m
constexpr double kLowest = 2e-3;   // m, centre of the lowest particle above the release plane
constexpr int kCount = 8;          // particles in the column
constexpr double kMonitor = 10e-3; // m below the release plane
constexpr double kOutflow = 20e-3; // m below the release plane

std::string columnDeck(const std::string& extra = "")
{
    stalkdem::test::SkinBondDeck b;
    return fmt::format(R"(
[simulation]
dt = {}
steps = 1
gravity = [0, 0, -9.81]
skin = "0.5 mm"
{}
[[lattice]]
material = "skin"
radius = {}
origin = [0, 0, {}]
counts = [1, 1, {}]
spacing = {}

[feed]
point = [0, 0, 0]
normal = [0, 0, 1]
velocity = [0, 0, {}]

[outflow]
point = [0, 0, {}]
normal = [0, 0, 1]

[[planes]]
name = "monitor"
point = [0, 0, {}]
normal = [0, 0, -1]
{}
)",
                       kDt, stalkdem::test::skinBondTables(b), kRadius, kLowest, kCount, kSpacing,
                       -kFeed, -kOutflow, -kMonitor, extra);
}

Simulation makeSimulation(const std::string& text)
{
    return Simulation(stalkdem::deck::parseDeck(text, "feed.toml").setup);
}

void runUntil(Simulation& sim, double t)
{
    while (sim.time() < t - 0.5 * kDt)
        sim.step();
}

double height(int k)
{
    return kLowest + kSpacing * k;
}

/// [simulation] and the soft material "m" of the two-sphere decks below.
std::string softSphereHead()
{
    return fmt::format(R"(
[simulation]
dt = {}
steps = 1
skin = "0.5 mm"
[[materials]]
name = "m"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 1000
)",
                       kDt);
}

TEST(Feed, HeldParticlesMoveRigidlyAndAreReleasedAtThePlane)
{
    Simulation sim = makeSimulation(columnDeck());
    ASSERT_EQ(sim.zones().held, static_cast<std::uint64_t>(kCount));
    // Half-way between releases, count the particles still above the plane: h > v t.
    for (int k = 0; k < 4; ++k)
    {
        const double t = (height(k) + 0.5 * kSpacing) / kFeed;
        runUntil(sim, t);
        EXPECT_EQ(sim.zones().held, static_cast<std::uint64_t>(kCount - k - 1)) << "t = " << t;
        const auto& p = sim.particles();
        for (std::size_t i = 0; i < p.n_owned; ++i)
            if (p.motion[i] & stalkdem::kHeld)
            {
                EXPECT_EQ(p.velocity[i].z(), -kFeed);
                EXPECT_NEAR(p.position[i].z(),
                            kLowest + kSpacing * double(p.gid[i] - 1) - kFeed * t, 1e-12);
            }
    }
}

TEST(Feed, ColumnReachesTheMonitorAtTheFeedSpeedAndIsRetiredPastTheOutflow)
{
    Simulation sim = makeSimulation(columnDeck());
    const double reach_monitor = (kLowest + kMonitor) / kFeed;
    runUntil(sim, reach_monitor - 20 * kDt);
    EXPECT_FALSE(std::isfinite(sim.zones().monitors[0].first_time));
    runUntil(sim, reach_monitor + 20 * kDt);
    const double first = sim.zones().monitors[0].first_time;
    EXPECT_NEAR(first, reach_monitor, 2 * kDt);
    EXPECT_EQ(sim.zones().monitors[0].past, 1u);

    const double reach_outflow = (kLowest + kOutflow) / kFeed;
    runUntil(sim, reach_outflow + 20 * kDt);
    const auto z = sim.zones();
    EXPECT_NEAR(z.first_retired, reach_outflow, 2 * kDt);
    ASSERT_EQ(z.retired, 1u);
    const auto& p = sim.particles();
    const std::size_t lowest = *sim.localIndex(1);
    EXPECT_DOUBLE_EQ(z.retired_mass.value(), p.mass[lowest]);
    const stalkdem::Vec3 at_retirement = p.position[lowest];
    runUntil(sim, reach_outflow + 2e-3);
    EXPECT_EQ(sim.particles().velocity[lowest].norm(), 0.0);
    EXPECT_EQ((sim.particles().position[lowest] - at_retirement).norm(), 0.0)
        << "a retired particle stays where it was";
    // The rest of the column still hangs from the feed and moves at its speed: neither the
    // bond to the retired particle nor a contact with it holds the next one back, so 2 ms later
    // their centres are v * 2 ms closer (they overlap: a retired particle is inert).
    const std::size_t next = *sim.localIndex(2);
    EXPECT_NEAR(sim.particles().velocity[next].z(), -kFeed, 5e-3);
    EXPECT_NEAR(sim.particles().position[next].z() - sim.particles().position[lowest].z(),
                kSpacing - kFeed * 2e-3, 2e-5);
}

TEST(Feed, HeldParticlesDoNotInteractUntilReleased)
{
    // Two held spheres overlapping by 1 mm: while both are held, no contact is evaluated and
    // they keep their distance; once the lower one is released the contact pushes it away.
    const std::string text = fmt::format(R"({}[[interactions]]
materials = ["m", "m"]
restitution = 0.5
friction = 0.5
[[particle]]
material = "m"
radius = {}
position = [0, 0, 5e-3]
[[particle]]
material = "m"
radius = {}
position = [0, 0, 8e-3]
[feed]
point = [0, 0, 0]
normal = [0, 0, 1]
velocity = [0, 0, {}]
)",
                                         softSphereHead(), kRadius, kRadius, -kFeed);
    Simulation sim = makeSimulation(text);
    runUntil(sim, 4e-3);
    const auto gap = [&]
    {
        return sim.particles().position[*sim.localIndex(2)].z() -
               sim.particles().position[*sim.localIndex(1)].z();
    };
    EXPECT_NEAR(gap(), 3e-3, 1e-12);
    EXPECT_EQ(sim.activeContacts(), 0u);
    runUntil(sim, 6e-3);
    EXPECT_EQ(sim.zones().held, 1u);
    EXPECT_GT(gap(), 3.1e-3) << "released, the lower sphere is pushed away by the contact";
}

TEST(Feed, HeldParticlesPassTheCrusherLidThatStopsAFreeOne)
{
    // The crusher's chute lid (runs/geometry/crusher_inlet_lid.stl, a steel plate at
    // z = 320 mm). A held sphere starting above it crosses it at exactly the feed speed (held
    // particles touch no body). A free sphere thrown up at 2 m/s from below, as fragments are
    // thrown back up the chute, bounces off it: without the lid it would be at
    // z = 0.31 + 2 x 0.01 = 0.33 m after 10 ms.
    const std::string lid =
        std::string(STALKDEM_SOURCE_DIR) + "/runs/geometry/crusher_inlet_lid.stl";
    const std::string text = fmt::format(R"({}[[materials]]
name = "steel"
youngs_modulus = 2e11
poisson_ratio = 0.3
density = 7850
[[interactions]]
materials = ["m", "m"]
restitution = 0.5
friction = 0.5
[[interactions]]
materials = ["m", "steel"]
restitution = 0.5
friction = 0.5
[[particle]]
material = "m"
radius = {}
position = [0, 0, "330 mm"]
[[particle]]
material = "m"
radius = {}
position = ["50 mm", 0, "310 mm"]
velocity = [0, 0, 2]
[feed]
point = [0, 0, "315 mm"]
normal = [0, 0, 1]
velocity = [0, 0, {}]
[[bodies]]
name = "feed_lid"
material = "steel"
[[bodies.meshes]]
file = "{}"
unit = "mm"
)",
                                         softSphereHead(), kRadius, kRadius, -kFeed, lid);
    Simulation sim = makeSimulation(text);
    ASSERT_EQ(sim.zones().held, 1u);
    double highest_free = 0;
    std::size_t touched = 0;
    while (sim.time() < 10e-3)
    {
        sim.step();
        const auto& p = sim.particles();
        const std::size_t held = *sim.localIndex(1), free = *sim.localIndex(2);
        EXPECT_EQ(p.velocity[held].z(), -kFeed);
        EXPECT_NEAR(p.position[held].z(), 0.330 - kFeed * sim.time(), 1e-12);
        highest_free = std::max(highest_free, p.position[free].z());
        // From 8 ms on the held sphere overlaps the plate; the free one is far below by then.
        if (sim.time() > 8.5e-3)
        {
            EXPECT_EQ(sim.bodyContacts(), 0u) << "t = " << sim.time();
        }
        touched = std::max(touched, sim.bodyContacts());
    }
    EXPECT_EQ(touched, 1u);
    EXPECT_EQ(sim.zones().held, 1u) << "still above the release plane at 315 mm";
    const auto& p = sim.particles();
    const std::size_t free = *sim.localIndex(2);
    EXPECT_LT(highest_free, 0.320 - 0.9 * kRadius) << "it reached the lid and no further";
    EXPECT_GT(highest_free, 0.320 - 1.01 * kRadius) << "it reached the lid";
    EXPECT_LT(p.velocity[free].z(), -0.5) << "it bounced back down (restitution 0.5)";
}

TEST(Feed, DeckErrorsNameTheKey)
{
    const auto dir = std::filesystem::temp_directory_path();
    auto replaced = [](std::string s, const std::string& from, const std::string& to)
    { return s.replace(s.find(from), from.size(), to); };
    const std::string ok = columnDeck();
    EXPECT_NE(stalkdem::test::deckErrorOf(
                  replaced(ok, "velocity = [0, 0, -1]", "velocity = [0, 0, 1]"), "feed.toml", dir)
                  .find("feed.velocity"),
              std::string::npos);
    EXPECT_NE(stalkdem::test::deckErrorOf(
                  replaced(ok, "normal = [0, 0, 1]\nvelocity", "normal = [0, 0, -1]\nvelocity"),
                  "feed.toml", dir)
                  .find("feed"),
              std::string::npos);
    EXPECT_NE(stalkdem::test::deckErrorOf(ok + "[[planes]]\nname = \"monitor\"\npoint = [0, 0, 0]\n"
                                               "normal = [0, 0, 1]\n",
                                          "feed.toml", dir)
                  .find("another [[planes]] entry"),
              std::string::npos);
    EXPECT_NE(stalkdem::test::deckErrorOf(ok + "[stop]\nplane = \"nowhere\"\n", "feed.toml", dir)
                  .find("no [[planes]] entry is named \"nowhere\""),
              std::string::npos);
    EXPECT_NE(stalkdem::test::deckErrorOf(ok + "[stop]\nplane = \"monitor\"\ndelay = -1\n",
                                          "feed.toml", dir)
                  .find("stop.delay"),
              std::string::npos);
    EXPECT_NE(stalkdem::test::deckErrorOf(ok + "[[motion]]\nids = [3]\nfix = [\"translation\"]\n",
                                          "feed.toml", dir)
                  .find("both held by [feed] and constrained by [[motion]]"),
              std::string::npos);
}

} // namespace
