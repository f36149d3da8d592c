/// \file
/// The softening bond (bond_model = "softening_bond", [[bonds]] fracture_energy) through a deck
/// and the full Simulation: two bonded spheres pulled apart at constant speed. Linear cohesive
/// softening (Hillerborg, Modeer & Petersson 1976, Cem. Concr. Res. 6, 773) predicts, for a
/// bond of area A = pi R_B^2 with fracture energy G_f:
///   the peak normal force F_c = sigma_c A; then the force decays with the plastic opening u
///   as F_c exp(-F_c u / (G_f A)) (strength 1 - W / (G_f A) with the dissipated work W);
///   the work done tends to G_f A, and all of it ends in the dissipated tally.
/// Bond values: the paper's Table 1 lower skin strength (sigma_c = 1.4182e8 Pa) with the
/// calibrated stiffness 1.9e11 N/m^3 and disk radius 0.42 mm (runs/paper), so the bond breaks
/// by stress within the 5 mm after-bonding contact radius.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/deck_error.hpp"
#include "support/skin_bond_deck.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

namespace
{

using stalkdem::BondBreakMode;
using stalkdem::Simulation;

constexpr double kSigma = 1.4182e8; // Pa, paper Table 1 lower skin
constexpr double kSn = 1.9e11;      // N/m^3, runs/paper calibrated lower skin
constexpr double kRb = 0.42e-3;     // m
const double kArea = std::numbers::pi * kRb * kRb;

std::string deckText(double fracture_energy, const std::string& model)
{
    stalkdem::test::SkinBondDeck d;
    d.normal_stiffness = kSn;
    d.shear_stiffness = 0.1 * kSn;
    d.sigma_c = kSigma;
    d.tau_c = 1e30;
    d.disk_radius = kRb;
    d.fracture_energy = fracture_energy;
    return fmt::format(R"(
[simulation]
dt = 1e-6
steps = 1
bond_model = "{}"
{}
[[particle]]
material = "skin"
radius = 2e-3
position = [0, 0, 0]

[[particle]]
material = "skin"
radius = 2e-3
position = [4.4e-3, 0, 0]

[[motion]]
ids = [1]
velocity = [0, 0, 0]

[[motion]]
ids = [2]
velocity = [0.1, 0, 0]
)",
                       model, stalkdem::test::skinBondTables(d));
}

TEST(SofteningBondPair, PullPeaksAtCriticalStressThenSoftensToTheSeparationLimit)
{
    const double gf = 2e5; // J/m^2; G_f A = 0.111 J, 3.8 x the elastic energy at the peak
    Simulation sim(stalkdem::deck::parseDeck(deckText(gf, "softening_bond"), "pair").setup);
    const double v = 0.1, dt = 1e-6, k = kSn * kArea, fc = kSigma * kArea, cap = gf * kArea;
    // Where the exponential law puts the force at F_c / 10: plastic opening
    // u = (G_f A / F_c) ln 10, plus the elastic stretch of that force.
    const double stretch = cap / fc * std::log(10.0) + 0.1 * fc / k;
    const auto n1 = static_cast<std::int64_t>(std::llround(stretch / (v * dt)));
    double peak = 0, work = 0;
    std::int64_t steps = 0;
    auto pullTo = [&](std::int64_t n)
    {
        for (; steps < n && sim.bonds().state[0] == BondBreakMode::kIntact; ++steps)
        {
            const double f0 = sim.bonds().normal_force[0].x();
            sim.step();
            const double f1 = sim.bonds().state[0] == BondBreakMode::kIntact
                                  ? sim.bonds().normal_force[0].x()
                                  : 0.0;
            peak = std::max(peak, f1);
            work += 0.5 * (f0 + f1) * v * dt; // the bond pulls particle 2 back with f
        }
    };
    pullTo(n1);
    ASSERT_EQ(sim.bonds().state[0], BondBreakMode::kIntact);
    EXPECT_NEAR(peak, fc, 1e-3 * fc);
    EXPECT_NEAR(sim.bonds().normal_force[0].x(), 0.1 * fc, 0.005 * fc);
    EXPECT_NEAR(sim.bonds().dissipated[0], 0.9 * cap, 0.01 * cap); // W = G_f A (1 - 1/10)
    // On to the separation limit (2 x 5 mm after-bonding radius, 5.6 mm of stretch): the bond
    // ends there, and everything the pull put in is in the simulation's dissipated tally.
    pullTo(200000);
    ASSERT_EQ(sim.bonds().state[0], BondBreakMode::kSeparation) << steps << " steps";
    EXPECT_NEAR(double(steps) * v * dt, 10e-3 - 4.4e-3, 2 * v * dt);
    EXPECT_GT(work, 0.97 * cap);
    EXPECT_LT(work, cap);
    EXPECT_NEAR(sim.energies().dissipated, work, 0.005 * work);
}

TEST(SofteningBondPair, ZeroFractureEnergyRunsAsParallelBond)
{
    Simulation a(stalkdem::deck::parseDeck(deckText(0.0, "softening_bond"), "a").setup);
    Simulation b(stalkdem::deck::parseDeck(deckText(0.0, "parallel_bond"), "b").setup);
    for (int k = 0; k < 12000; ++k)
    {
        a.step();
        b.step();
    }
    ASSERT_EQ(a.bonds().state[0], BondBreakMode::kTensile); // brittle: 0.75 mm at 0.1 mm/ms
    EXPECT_EQ(a.bonds().state[0], b.bonds().state[0]);
    EXPECT_EQ(a.energies().dissipated, b.energies().dissipated);
    EXPECT_EQ(a.particles().force[0], b.particles().force[0]);
}

TEST(SofteningBondPair, FractureEnergyNeedsTheSofteningModel)
{
    const std::string wrong_model = stalkdem::test::deckErrorOf(
        deckText(1e4, "parallel_bond"), "pair.toml", std::filesystem::current_path());
    EXPECT_NE(wrong_model.find("bonds[0].fracture_energy"), std::string::npos) << wrong_model;
    EXPECT_NE(wrong_model.find("softening_bond"), std::string::npos) << wrong_model;
    const std::string negative = stalkdem::test::deckErrorOf(
        deckText(-1.0, "softening_bond"), "pair.toml", std::filesystem::current_path());
    EXPECT_NE(negative.find("fracture_energy"), std::string::npos) << negative;
    EXPECT_NE(negative.find(">= 0 J/m^2"), std::string::npos) << negative;
    std::string law = deckText(1e4, "softening_bond");
    law.insert(law.find("[bonding]\n") + 10, "softening = \"cubic\"\n");
    const std::string unknown_law =
        stalkdem::test::deckErrorOf(law, "pair.toml", std::filesystem::current_path());
    EXPECT_NE(unknown_law.find("bonding.softening"), std::string::npos) << unknown_law;
    EXPECT_NE(unknown_law.find("linear"), std::string::npos) << unknown_law;
}

} // namespace
