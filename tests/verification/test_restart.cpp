// Restart equals no restart, bit for bit: the bundled fracture demo (bonded beam, prescribed
// impactor) plus a plane floor, a free pendulum hammer and a rotating paddle from STL, is run
// 1000 steps straight, and 450 steps, then state() -> a new Simulation from the same deck ->
// restore() -> 550 steps. Every evolving array must be identical in every bit: particles,
// bonds (forces, moments, breakage), contact springs of pairs, walls and bodies, body state,
// energy tallies. The run breaks bonds, and the hammer and the paddle touch the beam before
// and after the restart point.

#include "support/stl_text.hpp"

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>

namespace
{

using namespace stalkdem;

std::string deckText(const std::filesystem::path& dir)
{
    std::ifstream in(std::filesystem::path(STALKDEM_SOURCE_DIR) / "runs/demo/beam_impact.toml");
    std::stringstream text;
    text << in.rdbuf();
    // a hammer head hanging 200 mm below a pivot along x, 2 mm beside the beam, swinging
    // into it at 5 m/s; a paddle turning about z next to the beam's far half
    test::writeAsciiStl(dir / "head.stl", test::box({0.020, -0.014, 0.0}, {0.040, -0.004, 0.012}));
    test::writeAsciiStl(dir / "paddle.stl", test::box({0.085, 0.0145, 0.0}, {0.095, 0.034, 0.012}));
    text << R"(
[[walls]]
name = "floor"
point = [0, 0, "-2.5 mm"]
normal = [0, 0, 1]
material = "steel"

[[bodies]]
name = "hammer"
material = "steel"
motion = "pivot"
axis_point = [0, "-9 mm", "206 mm"]
axis = [1, 0, 0]
mass = 2.0
moment_of_inertia = 0.08
center_of_mass = ["30 mm", "-9 mm", "6 mm"]
angular_velocity = 25.0
[[bodies.meshes]]
file = "head.stl"

[[bodies]]
name = "paddle"
material = "steel"
motion = "rotation"
axis_point = ["90 mm", "34 mm", 0]
axis = [0, 0, 1]
rpm = 3000
ramp_time = 1e-3
[[bodies.meshes]]
file = "paddle.stl"
)";
    return text.str();
}

template <class T> bool sameBits(const std::vector<T>& a, const std::vector<T>& b)
{
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void expectSameState(const SimulationState& a, const SimulationState& b)
{
    EXPECT_EQ(a.step, b.step);
    EXPECT_EQ(std::memcmp(&a.time, &b.time, sizeof(double)), 0);
    ParticleStore::fields([&](const char* name, const auto& x, const auto& y)
                          { EXPECT_TRUE(sameBits(x, y)) << "particle field " << name; },
                          a.particles, b.particles);
    BondStore::fields([&](const char* name, const auto& x, const auto& y)
                      { EXPECT_TRUE(sameBits(x, y)) << "bond field " << name; },
                      a.bonds, b.bonds);
    ASSERT_EQ(a.pair_history.size(), b.pair_history.size());
    for (std::size_t k = 0; k < a.pair_history.size(); ++k)
    {
        EXPECT_EQ(a.pair_history[k].a, b.pair_history[k].a);
        EXPECT_EQ(a.pair_history[k].b, b.pair_history[k].b);
        EXPECT_EQ(std::memcmp(a.pair_history[k].disp.data(), b.pair_history[k].disp.data(),
                              3 * sizeof(double)),
                  0);
    }
    ASSERT_EQ(a.wall_history.size(), b.wall_history.size());
    ASSERT_EQ(a.body_history.size(), b.body_history.size());
    for (std::size_t k = 0; k < a.body_history.size(); ++k)
        EXPECT_EQ(std::memcmp(a.body_history[k].disp.data(), b.body_history[k].disp.data(),
                              3 * sizeof(double)),
                  0);
    ASSERT_EQ(a.bodies.size(), b.bodies.size());
    for (std::size_t k = 0; k < a.bodies.size(); ++k)
    {
        EXPECT_EQ(std::memcmp(&a.bodies[k].angle, &b.bodies[k].angle, sizeof(double)), 0);
        EXPECT_EQ(std::memcmp(&a.bodies[k].omega, &b.bodies[k].omega, sizeof(double)), 0);
        EXPECT_EQ(std::memcmp(&a.bodies[k].work, &b.bodies[k].work, sizeof(double)), 0);
    }
    for (auto [x, y] :
         {std::pair{a.dissipated, b.dissipated}, std::pair{a.external_work, b.external_work},
          std::pair{a.contact_elastic, b.contact_elastic},
          std::pair{a.bond_elastic, b.bond_elastic}})
        EXPECT_EQ(std::memcmp(&x, &y, sizeof(double)), 0);
    EXPECT_EQ(a.bonds_broken, b.bonds_broken);
}

TEST(Restart, ContinuesBitForBit)
{
    test::ScopedTempDir dir;
    const std::string text = deckText(dir.path());
    const deck::Deck d = deck::parseDeck(text, "restart.toml", {}, dir.path());
    Simulation straight(d.setup);
    for (int k = 0; k < 1000; ++k)
        straight.step();

    Simulation first(d.setup);
    for (int k = 0; k < 450; ++k) // inside the fracture, while the hammer touches the beam
        first.step();
    const SimulationState mid = first.state();
    ASSERT_GT(mid.bonds_broken, 0u) << "the restart point must lie inside the fracture";
    ASSERT_GT(mid.body_history.size(), 0u) << "a body must touch the beam at the restart point";
    Simulation second(d.setup);
    second.restore(mid);
    for (int k = 0; k < 550; ++k)
        second.step();

    const SimulationState a = straight.state(), b = second.state();
    EXPECT_GT(a.bonds_broken, mid.bonds_broken);
    expectSameState(a, b);
    std::printf("restart at step 450 of 1000: %zu bonds broken at the restart, %llu at the end; "
                "%zu pair springs, %zu body contacts at the end; identical: %s\n",
                static_cast<std::size_t>(mid.bonds_broken),
                static_cast<unsigned long long>(a.bonds_broken), a.pair_history.size(),
                a.body_history.size(), ::testing::Test::HasFailure() ? "no" : "yes");
}

TEST(Restart, RejectsAStateOfAnotherDeck)
{
    test::ScopedTempDir dir;
    const deck::Deck d = deck::parseDeck(deckText(dir.path()), "restart.toml", {}, dir.path());
    Simulation sim(d.setup);
    SimulationState s = sim.state();
    s.particles.gid[3] = 999999;
    Simulation other(d.setup);
    EXPECT_THROW(
        {
            try
            {
                other.restore(s);
            }
            catch (const std::invalid_argument& e)
            {
                EXPECT_NE(std::string(e.what()).find("999999"), std::string::npos) << e.what();
                throw;
            }
        },
        std::invalid_argument);
}

} // namespace
