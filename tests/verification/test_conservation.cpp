/// \file
/// Conservation laws of a free, bonded cluster: a 4 x 4 x 4 cubic lattice of 2 mm spheres,
/// 4.4 mm apart (the Hertz contacts never touch), bonded to its nearest and face-diagonal
/// neighbours (contact radius 3.5 mm: bonds below 7 mm, the 7.6 mm body diagonals excluded).
/// It starts with a rigid drift and spin plus random velocities and spins per particle; no
/// damping, no gravity, no walls, restitution 1. Newton's laws (momentum and angular
/// momentum, for action = reaction and torques that balance about any point) and the
/// conservative, time-reversible velocity-Verlet scheme (energy, up to its O(dt^2) bounded
/// fluctuation) then require, over 1e5 steps:
///   total momentum sum m v and angular momentum sum (m x cross v + I w) about the origin
///   constant to round-off, and mechanical energy (kinetic + bond elastic) to 1e-4.
/// Bond values are the paper's lower skin (Table 1); density 1000 kg/m^3 and E = 1e8 Pa are
/// assumptions.

#include "deck/deck.hpp"
#include "sim/simulation.hpp"
#include "support/skin_bond_deck.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

namespace
{

using stalkdem::Simulation;
using stalkdem::Vec3;

std::string vec(const Vec3& v)
{
    return fmt::format("[{:.17g}, {:.17g}, {:.17g}]", v.x(), v.y(), v.z());
}

/// The cluster deck with `dt` as the time step; particles are written one by one so each can
/// carry its own velocity and spin (seeded, the same on every machine).
std::string clusterDeck(double dt)
{
    std::string d = fmt::format(
        R"(
[simulation]
dt = {:.17g}
steps = 1

{})",
        dt,
        stalkdem::test::skinBondTables(
            {.restitution = 1.0, .contact_radius = 3.5e-3, .sigma_c = 1.4182e8, .tau_c = 1.243e7}));
    std::mt19937_64 rng(20240611);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double spacing = 4.4e-3, jitter = 0.05e-3;
    const Vec3 drift(0.01, -0.02, 0.005); // m/s, rigid drift
    const Vec3 spin(3.0, -2.0, 4.0);      // rad/s, rigid rotation about the lattice centre
    const Vec3 centre = Vec3::Constant(1.5 * spacing);
    for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 4; ++i)
            {
                const Vec3 x = spacing * Vec3(i, j, k) + jitter * Vec3(u(rng), u(rng), u(rng));
                const Vec3 v = drift + spin.cross(x - centre) +
                               5e-3 * Vec3(u(rng), u(rng), u(rng));        // +-5 mm/s
                const Vec3 w = spin + 20.0 * Vec3(u(rng), u(rng), u(rng)); // +-20 rad/s
                d += fmt::format("\n[[particle]]\nmaterial = \"skin\"\nradius = \"2 mm\"\n"
                                 "position = {}\nvelocity = {}\nangular_velocity = {}\n",
                                 vec(x), vec(v), vec(w));
            }
    return d;
}

struct Totals
{
    Vec3 momentum = Vec3::Zero(), angular = Vec3::Zero();
    double momentum_scale = 0, angular_scale = 0; ///< sum of magnitudes, for relative errors
};

Totals totals(const Simulation& sim)
{
    const auto& p = sim.particles();
    Totals t;
    for (std::size_t i = 0; i < p.n_owned; ++i)
    {
        const Vec3 mv = p.mass[i] * p.velocity[i];
        const Vec3 spin = p.inertia[i] * p.angular_velocity[i];
        t.momentum += mv;
        t.angular += p.position[i].cross(mv) + spin;
        t.momentum_scale += mv.norm();
        t.angular_scale += p.position[i].norm() * mv.norm() + spin.norm();
    }
    return t;
}

TEST(BondedClusterConservation, MomentumAngularMomentumAndEnergy)
{
    // dt = 1/25 of the code's critical step estimate (Gershgorin bound of the bond springs).
    const double dt = []
    {
        const Simulation probe(stalkdem::deck::parseDeck(clusterDeck(1e-9), "conservation").setup);
        return 0.04 * probe.timeStepReport().critical();
    }();
    Simulation sim(stalkdem::deck::parseDeck(clusterDeck(dt), "conservation").setup);
    ASSERT_EQ(sim.particles().n_owned, 64u);
    // 144 nearest-neighbour + 216 face-diagonal bonds in a 4 x 4 x 4 cube.
    ASSERT_EQ(sim.bonds().size(), 360u);

    const Totals t0 = totals(sim);
    const double e0 = sim.energies().mechanical();
    double max_dp = 0, max_dl = 0, max_de = 0, max_bond_energy = 0;
    double de_first = 0, de_last = 0; // mean relative energy error, first / last tenth
    const int steps = 100000, samples = steps / 100;
    for (int s = 1; s <= steps; ++s)
    {
        sim.step();
        if (s % 100 != 0)
            continue;
        const Totals t = totals(sim);
        const auto e = sim.energies();
        max_dp = std::max(max_dp, (t.momentum - t0.momentum).norm() / t0.momentum_scale);
        max_dl = std::max(max_dl, (t.angular - t0.angular).norm() / t0.angular_scale);
        const double de = (e.mechanical() - e0) / e0;
        max_de = std::max(max_de, std::abs(de));
        if (s <= steps / 10)
            de_first += de / (samples / 10);
        else if (s > steps - steps / 10)
            de_last += de / (samples / 10);
        max_bond_energy = std::max(max_bond_energy, e.bond_elastic);
    }
    const auto e = sim.energies();
    std::printf("cluster: dt %.4e s, %d steps (%.4g s), %zu bonds intact, contacts %zu\n", dt,
                steps, sim.time(), sim.bonds().intact(), sim.activeContacts());
    std::printf("  max |dP| / sum m|v|          = %.3e\n", max_dp);
    std::printf("  max |dL| / sum(|x| m|v| + I|w|) = %.3e\n", max_dl);
    std::printf("  max |dE| / E0                = %.3e  (E0 %.6e J, peak bond energy %.3e J)\n",
                max_de, e0, max_bond_energy);
    std::printf("  mean dE / E0: first tenth %.3e, last tenth %.3e\n", de_first, de_last);

    // The test must exercise the bonds: elastic energy must take a real share of E0.
    EXPECT_GT(max_bond_energy, 0.05 * e0);
    EXPECT_EQ(sim.bonds().intact(), 360u) << "no bond may break";
    EXPECT_EQ(sim.activeContacts(), 0u) << "the Hertz contacts must stay open";
    EXPECT_EQ(e.dissipated, 0.0);
    EXPECT_EQ(e.external_work, 0.0);
    // Round-off: 1e-10 of the magnitude sums (each step's force sums cancel to ~1e-16).
    EXPECT_LT(max_dp, 1e-10);
    EXPECT_LT(max_dl, 1e-10);
    // Velocity Verlet's energy error is bounded, O((w dt)^2): 3e-5 of E0 at dt = critical / 25
    // (measured: 4x smaller at half the step, no growth with time). A non-conservative bond
    // update would instead drift: the mean error of the last tenth of the run must stay within
    // 2e-5 of that of the first tenth.
    EXPECT_LT(max_de, 1e-4);
    EXPECT_LT(std::abs(de_last - de_first), 2e-5);
}

} // namespace
