// Restart equals no restart, bit for bit: the bundled fracture demo (bonded beam, prescribed
// impactor) plus a plane floor, a free pendulum hammer and a rotating paddle from STL, is run
// 1000 steps straight, and 450 steps, then state() -> a new Simulation from the same deck ->
// restore() -> 550 steps. Every evolving array must be identical in every bit: particles,
// bonds (forces, moments, breakage), contact springs of pairs, walls and bodies, body state,
// energy tallies. The run breaks bonds, and the hammer and the paddle touch the beam before
// and after the restart point.

#include "support/fracture_deck.hpp"
#include "support/state_compare.hpp"

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace
{

using namespace stalkdem;

std::string deckText(const std::filesystem::path& dir)
{
    return test::fractureDeckText(dir);
}

/// Every evolving array, and (one rank: the same summation order) the energy tallies.
void expectSameState(const SimulationState& a, const SimulationState& b)
{
    EXPECT_EQ(std::memcmp(&a.time, &b.time, sizeof(double)), 0);
    test::expectSameDynamics(a, b);
    for (auto [x, y] :
         {std::pair{a.dissipated, b.dissipated}, std::pair{a.external_work, b.external_work},
          std::pair{a.contact_elastic, b.contact_elastic},
          std::pair{a.bond_elastic, b.bond_elastic}})
        EXPECT_EQ(std::memcmp(&x, &y, sizeof(double)), 0);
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
