// The same answer on any number of ranks (issue 4). Run by ctest under mpiexec -n 1, 2, 3, 4.
// Each test runs a deck once on one rank without any decomposition (the reference, on rank 0)
// and once decomposed over all ranks (MpiDomain over MPI_COMM_WORLD, also on one rank, so the
// migration and ghost code runs there too), and requires the gathered states to be identical in
// every bit: positions, velocities, angular velocities, forces, bonds (forces, moments, stresses,
// breakage), contact springs of pairs, walls and bodies, body poses and rates. Every run also
// checks the conservation of particles and bonds (intact + broken = formed).

#include "support/fracture_deck.hpp"
#include "support/skin_bond_deck.hpp"
#include "support/state_compare.hpp"

#include "deck/deck.hpp"
#include "decomposition/mpi_domain.hpp"
#include "driver/run_driver.hpp"
#include "io/checkpoint.hpp"
#include "sim/simulation.hpp"
#include "sim/state_codec.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>

namespace
{

using namespace stalkdem;

int worldRank()
{
    int r = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}

int worldSize()
{
    int s = 0;
    MPI_Comm_size(MPI_COMM_WORLD, &s);
    return s;
}

std::string fractureDeck(const std::filesystem::path& dir)
{
    return test::fractureDeckText(dir);
}

/// Rank 0: the serial reference after `steps` (canonical order); other ranks: empty.
SimulationState serialReference(const deck::Deck& d, int steps)
{
    if (worldRank() != 0)
        return {};
    Simulation sim(d.setup);
    for (int k = 0; k < steps; ++k)
        sim.step();
    return codec::merge({sim.state()});
}

/// Rank 0's state on every rank.
SimulationState broadcastFromRoot(SimulationState s)
{
    codec::Bytes bytes;
    if (worldRank() == 0)
        codec::pack(s, bytes);
    std::uint64_t n = bytes.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    bytes.resize(n);
    MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_BYTE, 0, MPI_COMM_WORLD);
    std::size_t off = 0;
    return codec::unpack(bytes, off);
}

/// Particles and bonds are conserved: every particle owned once, intact + discharged + broken =
/// formed.
void expectConserved(const Simulation& sim, std::uint64_t particles, std::uint64_t bonds_formed)
{
    std::uint64_t v[3] = {sim.particles().n_owned, sim.bondCounts().total(),
                          sim.bondCounts().intact + sim.bondCounts().discharged};
    MPI_Allreduce(MPI_IN_PLACE, v, 3, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    std::uint64_t broken = sim.brokenBonds();
    MPI_Allreduce(MPI_IN_PLACE, &broken, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(v[0], particles);
    EXPECT_EQ(v[1], bonds_formed);
    EXPECT_EQ(v[2] + broken, bonds_formed);
}

void expectTalliesClose(const SimulationState& a, const SimulationState& b)
{
    // Energy tallies are summed per rank, then over the ranks: equal to round-off only.
    for (auto [x, y] :
         {std::pair{a.dissipated, b.dissipated}, std::pair{a.external_work, b.external_work},
          std::pair{a.contact_elastic, b.contact_elastic},
          std::pair{a.bond_elastic, b.bond_elastic}})
        EXPECT_NEAR(x, y, 1e-11 * std::max(1.0, std::abs(x)));
}

struct RunResult
{
    SimulationState state;
    std::size_t repartitions = 0;
    std::uint64_t cross_rank_bonds = 0; ///< intact bonds with one particle a ghost, all ranks
};

RunResult runDecomposed(const deck::Deck& d, int steps, decomposition::MpiDomainOptions opt = {})
{
    decomposition::MpiDomain domain(MPI_COMM_WORLD, opt);
    Simulation sim(d.setup, &domain);
    const std::uint64_t n = d.setup.particles.size();
    const std::uint64_t formed_at_start = [&]
    {
        std::uint64_t f = sim.bondCounts().total();
        MPI_Allreduce(MPI_IN_PLACE, &f, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
        return f;
    }();
    RunResult r;
    for (int k = 0; k < steps; ++k)
    {
        sim.step();
        r.repartitions += domain.takeRebalanceEvents().size();
        if (k == steps / 2)
        {
            const BondStore& b = sim.bonds();
            for (std::size_t j = 0; j < b.size(); ++j)
                r.cross_rank_bonds += b.state[j] == BondBreakMode::kIntact &&
                                      b.a[j] < sim.particles().n_owned &&
                                      b.b[j] >= sim.particles().n_owned;
        }
    }
    MPI_Allreduce(MPI_IN_PLACE, &r.cross_rank_bonds, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    expectConserved(sim, n, formed_at_start);
    r.state = gatherState(sim, MPI_COMM_WORLD);
    return r;
}

TEST(RankIndependence, FractureWallsPendulumAndRotor)
{
    test::ScopedTempDir dir;
    const deck::Deck d = deck::parseDeck(fractureDeck(dir.path()), "fracture.toml", {}, dir.path());
    constexpr int kSteps = 1000;
    const SimulationState ref = serialReference(d, kSteps);
    const RunResult par = runDecomposed(d, kSteps);
    if (worldSize() > 1)
    {
        EXPECT_GT(par.cross_rank_bonds, 0u) << "no bond crosses a rank boundary";
    }
    if (worldRank() != 0)
        return;
    ASSERT_GT(ref.bonds_broken, 0u) << "the run must fracture";
    ASSERT_GT(ref.pair_history.size(), 0u);
    test::expectSameDynamics(ref, par.state);
    expectTalliesClose(ref, par.state);
    std::printf("%d ranks, %d steps: %llu bonds broken, %zu pair springs, %llu bonds across "
                "ranks at mid-run; identical: %s\n",
                worldSize(), kSteps, static_cast<unsigned long long>(ref.bonds_broken),
                ref.pair_history.size(), static_cast<unsigned long long>(par.cross_rank_bonds),
                ::testing::Test::HasFailure() ? "no" : "yes");
}

TEST(RankIndependence, SofteningBonds)
{
    // The fracture deck with softening bonds: their dissipated work is per-bond state that
    // must migrate with the bond. G_f = 3e5 J/m^2 is about twice the elastic energy per area of
    // a Table 1 bond at its shear peak (tau_c^2 / 2 S_t = 1.4e5), so struck bonds yield.
    test::ScopedTempDir dir;
    std::string text = fractureDeck(dir.path());
    auto put = [&](const std::string& after, const std::string& line)
    {
        for (std::size_t at = text.find(after); at != std::string::npos;
             at = text.find(after, at + after.size() + line.size()))
            text.insert(text.find('\n', at) + 1, line);
    };
    put("[simulation]", "bond_model = \"softening_bond\"\n");
    put("disk_radius =", "fracture_energy = 3e5\n");
    const deck::Deck d = deck::parseDeck(text, "softening.toml", {}, dir.path());
    constexpr int kSteps = 1000;
    const SimulationState ref = serialReference(d, kSteps);
    const RunResult par = runDecomposed(d, kSteps);
    if (worldRank() != 0)
        return;
    const auto& w = ref.bonds.dissipated;
    ASSERT_GT(std::count_if(w.begin(), w.end(), [](double x) { return x > 0; }), 0)
        << "no bond softened";
    test::expectSameDynamics(ref, par.state);
    expectTalliesClose(ref, par.state);
}

TEST(RankIndependence, BondEffects)
{
    // The fracture deck with per-bond random strengths (Weibull, CoV 0.4) and a rate factor:
    // a bond's strength is drawn from its particle ids, so whichever rank forms it draws the
    // same, and the fracture pattern does not change with the rank count.
    test::ScopedTempDir dir;
    const std::string text = fractureDeck(dir.path()) + R"(
[[effects]]
type = "weibull"
magnitude = 0.4
seed = 3

[[effects]]
type = "rate"
magnitude = 0.05
loading_rate = 1.0
)";
    const deck::Deck d = deck::parseDeck(text, "effects.toml", {}, dir.path());
    constexpr int kSteps = 1000;
    const SimulationState ref = serialReference(d, kSteps);
    const RunResult par = runDecomposed(d, kSteps);
    if (worldRank() != 0)
        return;
    const auto& sc = ref.bonds.sigma_crit;
    ASSERT_FALSE(sc.empty());
    EXPECT_NE(*std::min_element(sc.begin(), sc.end()), *std::max_element(sc.begin(), sc.end()))
        << "the bonds' strengths scatter";
    ASSERT_GT(ref.bonds_broken, 0u) << "the run must fracture";
    test::expectSameDynamics(ref, par.state);
    expectTalliesClose(ref, par.state);
}

TEST(RankIndependence, FeedOutflowAndMonitors)
{
    // A bonded 3 x 3 x 12 column held by a feed at 10 m/s above z = 0 runs into 40 loose
    // spheres rising at 8 m/s; what passes z = -35 mm is retired, and a monitor notes the first
    // crossing of z = -28 mm. Releases and retirements change which pairs interact on every
    // rank at once; the held flags must travel with migrating particles and their ghosts.
    test::SkinBondDeck b;
    b.sigma_c = 2e6; // Pa: weak enough for the collisions to break bonds
    b.tau_c = 2e6;
    const std::string text = fmt::format(R"(
[simulation]
dt = 1e-6
steps = 1
gravity = [0, 0, -9.81]
skin = "0.5 mm"
{}
[[lattice]]
material = "skin"
radius = 2e-3
origin = [0, 0, 2e-3]
counts = [3, 3, 12]
spacing = 4e-3

[[random_box]]
material = "skin"
radius = 2e-3
min = [-8e-3, -8e-3, -20e-3]
max = [16e-3, 16e-3, -6e-3]
count = 40
seed = 3
velocity = [0, 0, 8]

[feed]
point = [0, 0, 0]
normal = [0, 0, 1]
velocity = [0, 0, -10]

[outflow]
point = [0, 0, -35e-3]
normal = [0, 0, 1]

[[planes]]
name = "below"
point = [0, 0, -28e-3]
normal = [0, 0, -1]
)",
                                         test::skinBondTables(b));
    const deck::Deck d = deck::parseDeck(text, "feed.toml");
    constexpr int kSteps = 4000;
    const SimulationState ref = serialReference(d, kSteps);
    const RunResult par = runDecomposed(d, kSteps);
    if (worldRank() != 0)
        return;
    const auto& m = ref.particles.motion;
    const auto count = [&](std::uint8_t flag)
    { return std::count_if(m.begin(), m.end(), [&](std::uint8_t x) { return (x & flag) != 0; }); };
    EXPECT_GT(count(kHeld), 0) << "part of the column is still held";
    EXPECT_LT(count(kHeld), 108) << "part of the column was released";
    EXPECT_GT(count(kRetired), 0) << "something passed the outflow";
    ASSERT_EQ(ref.first_past.size(), 2u);
    EXPECT_TRUE(std::isfinite(ref.first_past[0]));
    EXPECT_GT(ref.bonds_broken, 0u);
    test::expectSameDynamics(ref, par.state);
    expectTalliesClose(ref, par.state);
}

/// The fracture deck for 800 steps, serially and decomposed with a repartition check at any
/// imbalance every 150 steps, held back by `payback` (MpiDomainOptions::rebalance_payback).
std::pair<SimulationState, RunResult> repartitioningRun(double payback)
{
    test::ScopedTempDir dir;
    const deck::Deck d = deck::parseDeck(fractureDeck(dir.path()), "fracture.toml", {}, dir.path());
    constexpr int kSteps = 800;
    decomposition::MpiDomainOptions opt;
    opt.rebalance_threshold = 1.0; // any imbalance
    opt.rebalance_interval = 150;
    opt.rebalance_payback = payback;
    SimulationState ref = serialReference(d, kSteps);
    return {std::move(ref), runDecomposed(d, kSteps, opt)};
}

TEST(RankIndependence, RepartitionsDuringTheRun)
{
    const auto [ref, par] = repartitioningRun(0.0); // whatever a repartition costs
    // the first partition counts too; more than one means repartitions during the run
    EXPECT_GE(par.repartitions, worldSize() > 1 ? 2u : 1u);
    if (worldRank() != 0)
        return;
    test::expectSameDynamics(ref, par.state);
    std::printf("%d ranks: %zu partitions during 800 steps; identical: %s\n", worldSize(),
                par.repartitions, ::testing::Test::HasFailure() ? "no" : "yes");
}

TEST(RankIndependence, PaybackHoldsBackRepartitions)
{
    // The same run, but a repartition must first be paid for by a million times its own
    // cost in time lost to imbalance: 800 steps of this small deck never lose that much, so
    // only the first partition is made (and the answer is the same).
    const auto [ref, par] = repartitioningRun(1e6);
    EXPECT_EQ(par.repartitions, 1u);
    if (worldRank() != 0)
        return;
    test::expectSameDynamics(ref, par.state);
}

/// A bonded bar clamped at x = 0 and bent by a tip moving at 20 m/s, on cells of three sizes so
/// that the rank boundaries cut it at different bonds.
std::string barDeck()
{
    return R"(
[simulation]
dt = 2e-7
steps = 1500
gravity = [0, 0, 0]
skin = "0.3 mm"
[output]
snapshots = false
[[materials]]
name = "pulp"
youngs_modulus = 5e8
poisson_ratio = 0.3
density = 1000
[[interactions]]
materials = ["pulp", "pulp"]
restitution = 0.5
friction = 0.5
[bonding]
time = 0.0
contact_radius = "1.1 mm"
contact_radius_after = "1.6 mm"
[[bonds]]
materials = ["pulp", "pulp"]
normal_stiffness = 2e12
shear_stiffness = 8e11
critical_normal_stress = 4e7
critical_shear_stress = 2e7
disk_radius = "0.8 mm"
[[lattice]]
material = "pulp"
radius = "1 mm"
origin = [0, 0, 0]
counts = [36, 3, 3]
spacing = "2 mm"
[[motion]]
region_min = ["-1 mm", "-1 mm", "-1 mm"]
region_max = ["3 mm", "5 mm", "5 mm"]
fix = ["translation", "rotation"]
[[motion]]
region_min = ["69 mm", "-1 mm", "-1 mm"]
region_max = ["71 mm", "5 mm", "5 mm"]
fix = ["translation"]
velocity = [0, 0, 20.0]
)";
}

TEST(RankIndependence, BondedBarCutByEveryBoundary)
{
    const deck::Deck d = deck::parseDeck(barDeck(), "bar.toml");
    const SimulationState ref = serialReference(d, 1500);
    for (double cell : {0.0, 0.0047, 0.0071, 0.0113})
    {
        decomposition::MpiDomainOptions opt;
        opt.min_cell_size = cell;
        const RunResult par = runDecomposed(d, 1500, opt);
        if (worldSize() > 1)
        {
            EXPECT_GT(par.cross_rank_bonds, 0u) << "cell " << cell;
        }
        if (worldRank() != 0)
            continue;
        ASSERT_GT(ref.bonds_broken, 0u) << "the bar must break";
        SCOPED_TRACE(::testing::Message() << "cell size " << cell);
        test::expectSameDynamics(ref, par.state);
        std::printf("bar, %d ranks, cells >= %.4g m: %llu bonds across ranks, %llu broken\n",
                    worldSize(), cell, static_cast<unsigned long long>(par.cross_rank_bonds),
                    static_cast<unsigned long long>(ref.bonds_broken));
    }
}

/// Two bonded blocks colliding in free space (no gravity, walls or loads): momentum is
/// conserved on every rank count, and the result is that of one rank.
TEST(RankIndependence, FreeCollisionConservesMomentum)
{
    const std::string text = barDeck().substr(0, barDeck().find("[[lattice]]")) + R"(
[[lattice]]
material = "pulp"
radius = "1 mm"
origin = [0, 0, 0]
counts = [8, 4, 4]
spacing = "2 mm"
velocity = [3, 0, 0]
[[lattice]]
material = "pulp"
radius = "1 mm"
origin = ["16.2 mm", "1 mm", "1 mm"]
counts = [8, 4, 4]
spacing = "2 mm"
velocity = [-3, 0.5, 0]
)";
    const deck::Deck d = deck::parseDeck(text, "collision.toml");
    const SimulationState ref = serialReference(d, 1500);
    const RunResult par = runDecomposed(d, 1500);
    if (worldRank() != 0)
        return;
    test::expectSameDynamics(ref, par.state);
    Vec3 p0 = Vec3::Zero(), p1 = Vec3::Zero();
    const ParticleStore& initial = d.setup.particles;
    for (std::size_t i = 0; i < initial.size(); ++i)
        p0 += initial.mass[i] * initial.velocity[i];
    for (std::size_t i = 0; i < par.state.particles.size(); ++i)
        p1 += par.state.particles.mass[i] * par.state.particles.velocity[i];
    EXPECT_LT((p1 - p0).norm(), 1e-12 * p0.norm());
    EXPECT_GT(ref.pair_history.size(), 0u) << "the blocks must touch";
}

/// Ghost lists against a serial brute-force search: on every rank, every particle within the
/// interaction range of an owned particle is held (owned or ghost), and the contact pairs that
/// touch an owned particle are exactly the brute-force pairs closer than r_a + r_b + skin.
void expectGhostsComplete(const Simulation& sim, const SimulationState& all)
{
    const ParticleStore& p = sim.particles();
    const double range = sim.domain().interaction_range;
    const double skin = sim.setup().skin;
    std::set<std::pair<GlobalId, GlobalId>> want, have;
    std::size_t missing = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i)
        for (std::size_t j = 0; j < all.particles.size(); ++j)
        {
            const GlobalId gj = all.particles.gid[j];
            if (gj == p.gid[i])
                continue;
            const double dist = (all.particles.position[j] - p.position[i]).norm();
            if (dist < range && !sim.localIndex(gj))
                ++missing;
            if (dist < p.radius[i] + all.particles.radius[j] + skin)
                want.insert({std::min(p.gid[i], gj), std::max(p.gid[i], gj)});
        }
    for (const IndexPair& pr : sim.neighborPairs())
        have.insert({p.gid[pr.a], p.gid[pr.b]});
    EXPECT_EQ(missing, 0u) << "particles within range but not held on rank " << worldRank();
    EXPECT_TRUE(want == have) << "rank " << worldRank() << ": " << want.size()
                              << " brute-force pairs, " << have.size() << " listed";
}

TEST(GhostLists, MatchBruteForceSearch)
{
    test::ScopedTempDir dir;
    const deck::Deck d = deck::parseDeck(fractureDeck(dir.path()), "fracture.toml", {}, dir.path());
    decomposition::MpiDomain domain(MPI_COMM_WORLD);
    Simulation sim(d.setup, &domain);
    std::size_t checks = 0;
    for (int k = 0; k < 600 && checks < 4; ++k)
    {
        const std::size_t builds = sim.neighborBuilds();
        if (k > 0)
            sim.step();
        if (k > 0 && sim.neighborBuilds() == builds)
            continue;
        // every rank needs every particle for the brute force
        const SimulationState all = broadcastFromRoot(gatherState(sim, MPI_COMM_WORLD));
        expectGhostsComplete(sim, all);
        ++checks;
    }
    EXPECT_EQ(checks, 4u);
}

/// Restart equals no restart, also on another rank count: 450 steps on all ranks, a
/// checkpoint file, then 550 steps on fewer ranks (one less; one on a single-rank run).
TEST(Restart, CheckpointContinuesOnAnotherRankCount)
{
    test::ScopedTempDir dir;
    const deck::Deck d = deck::parseDeck(fractureDeck(dir.path()), "fracture.toml", {}, dir.path());
    const SimulationState ref = serialReference(d, 1000);
    // rank 0's folder holds the checkpoint; its name goes to every rank
    std::string file = (dir.path() / "checkpoint.h5").string();
    int len = static_cast<int>(file.size());
    MPI_Bcast(&len, 1, MPI_INT, 0, MPI_COMM_WORLD);
    file.resize(static_cast<std::size_t>(len));
    MPI_Bcast(file.data(), len, MPI_CHAR, 0, MPI_COMM_WORLD);
    {
        decomposition::MpiDomain domain(MPI_COMM_WORLD);
        Simulation first(d.setup, &domain);
        for (int k = 0; k < 450; ++k)
            first.step();
        const SimulationState mid = gatherState(first, MPI_COMM_WORLD);
        if (worldRank() == 0)
        {
            ASSERT_GT(mid.bonds_broken, 0u);
            io::writeCheckpoint(file, mid, "fracture.toml");
        }
    }
    MPI_Barrier(MPI_COMM_WORLD);
    const int continue_on = std::max(1, worldSize() - 1);
    MPI_Comm sub = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, worldRank() < continue_on ? 0 : MPI_UNDEFINED, worldRank(),
                   &sub);
    if (sub == MPI_COMM_NULL)
        return;
    const SimulationState saved = io::readCheckpoint(file);
    decomposition::MpiDomain domain(sub);
    Simulation second(d.setup, &domain);
    second.restore(saved);
    for (int k = 0; k < 550; ++k)
        second.step();
    const SimulationState end = gatherState(second, sub);
    MPI_Comm_free(&sub);
    if (worldRank() != 0)
        return;
    test::expectSameDynamics(ref, end);
    expectTalliesClose(ref, end);
    std::printf("checkpoint at step 450 on %d ranks, continued on %d: identical: %s\n", worldSize(),
                continue_on, ::testing::Test::HasFailure() ? "no" : "yes");
}

/// A bond whose partner is neither owned nor a ghost where its other particle is owned is an
/// error naming both particles, on every rank at once (none is left waiting), never a silent
/// loss: a restored state with an extra intact bond between two particles owned by different
/// ranks and far beyond the interaction range of each other.
TEST(Migration, ABondWithoutItsPartnerIsAnErrorNamingBoth)
{
    const deck::Deck d = deck::parseDeck(barDeck(), "bar.toml");
    decomposition::MpiDomain domain(MPI_COMM_WORLD);
    Simulation sim(d.setup, &domain);
    if (worldSize() == 1)
        GTEST_SKIP() << "on one rank every particle is held";
    // a: the particle at the clamped end (gid 1); b: the particle farthest from it among those
    // owned by other ranks
    const ParticleStore& p = sim.particles();
    const Vec3 xa = d.setup.particles.position[0];
    const GlobalId a = d.setup.particles.gid[0];
    const bool own_a = sim.localIndex(a) && *sim.localIndex(a) < p.n_owned;
    struct
    {
        double dist;
        int gid;
    } far{-1.0, 0};
    for (std::size_t i = 0; i < p.n_owned && !own_a; ++i)
        if (const double r = (p.position[i] - xa).norm(); r > far.dist)
            far = {r, static_cast<int>(p.gid[i])};
    MPI_Allreduce(MPI_IN_PLACE, &far, 1, MPI_DOUBLE_INT, MPI_MAXLOC, MPI_COMM_WORLD);
    const auto b = static_cast<GlobalId>(far.gid);
    ASSERT_GT(far.dist, 4 * sim.domain().interaction_range);

    SimulationState s = gatherState(sim, MPI_COMM_WORLD);
    if (worldRank() == 0)
    {
        std::vector<std::size_t> first{0};
        codec::appendBonds(s.bonds, s.bonds, first); // a copy of an intact bond ...
        s.bonds.gid_a.back() = a;                    // ... between a and b
        s.bonds.gid_b.back() = b;
        s.bonds.state.back() = BondBreakMode::kIntact;
    }
    // restore() wants the whole state on every rank, as each reads the checkpoint file
    s = broadcastFromRoot(std::move(s));
    Simulation other(d.setup, &domain);
    int threw = 0, named = 0;
    try
    {
        other.restore(s);
    }
    catch (const std::runtime_error& e)
    {
        threw = 1;
        const std::string what = e.what();
        named = what.find(std::to_string(a)) != std::string::npos &&
                what.find(std::to_string(b)) != std::string::npos;
        if (named)
            std::printf("rank %d: %s\n", worldRank(), what.c_str());
    }
    int all_threw = threw, any_named = named;
    MPI_Allreduce(MPI_IN_PLACE, &all_threw, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &any_named, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    EXPECT_EQ(all_threw, 1) << "every rank must stop";
    EXPECT_EQ(any_named, 1) << "a rank must name particles " << a << " and " << b;
}

} // namespace
