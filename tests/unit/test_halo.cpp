/// \file
/// Particle ownership, migration plans and ghost (halo) export lists (decomposition/, issue 4),
/// checked serially against brute force computed here: ownership against the part of each
/// particle's cell, ghost lists against an O(N^2) search over all particle pairs (the exact
/// version must equal it, the production cell-region version must contain it), the soundness
/// of the superset against the distance from each ghost to every cell of its destination
/// (computed here over all cells, not just the 26 neighbours), and the migration plan by
/// applying it with set operations to the old owned lists. Random inputs use fixed seeds.
/// Tolerances: exact comparisons of gid lists; the soundness check allows a relative 1e-9 on
/// the squared reach (the production code's documented slack is 1e-12); per rank, the superset
/// is bounded by 1.0 x the owned count (measured 0.14-0.50) and by 3.5 x (uniform reach,
/// measured 1.8-3.0) or 6 x (per-particle reach, measured 3.0-5.0) the exact ghost count at
/// this density of 2 particles per cell (printed as [halo] lines).

#include "decomposition/cell_graph.hpp"
#include "decomposition/halo.hpp"
#include "decomposition/ownership.hpp"
#include "decomposition/partition.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <iostream>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <tuple>
#include <vector>

namespace
{

using stalkdem::GlobalId;
using stalkdem::Vec3;
using namespace stalkdem::decomposition;

using Triple = std::tuple<int, int, GlobalId>; // (from, to, gid)

constexpr double kRange = 1.0;
constexpr double kBox = 10.0;
constexpr std::size_t kParticles = 2000;

/// Random particles in the box, a margin of 0.3 range outside it on every side so that some
/// are clamped into boundary cells; unique random gids (not 0..N-1, not sorted).
struct Scene
{
    std::vector<Vec3> positions;
    std::vector<GlobalId> gids;
};

Scene randomScene(std::uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.3, kBox + 0.3);
    Scene s;
    for (std::size_t p = 0; p < kParticles; ++p)
    {
        s.positions.emplace_back(u(rng), u(rng), u(rng));
    }
    std::vector<GlobalId> pool(3 * kParticles);
    std::iota(pool.begin(), pool.end(), GlobalId{1});
    std::shuffle(pool.begin(), pool.end(), rng);
    s.gids.assign(pool.begin(), pool.begin() + static_cast<std::ptrdiff_t>(kParticles));
    return s;
}

CellGrid makeGrid()
{
    return CellGrid(Vec3(0, 0, 0), Vec3(kBox, kBox, kBox), kRange);
}

std::vector<int> partitionFor(const CellGrid& grid, const std::vector<Vec3>& positions, int parts)
{
    return partitionCells(makeCellGraph(grid, positions), parts);
}

std::set<Triple> asSet(const RankPairLists& lists)
{
    std::set<Triple> out;
    for (const auto& link : lists.links())
    {
        for (const GlobalId g : lists.gids(link.from, link.to))
        {
            out.emplace(link.from, link.to, g);
        }
    }
    return out;
}

/// Brute force over all pairs: j goes from owner(j) to owner(i) when |x_i - x_j| < reach_j.
std::set<Triple> bruteForceGhosts(const Scene& s, const std::vector<int>& owner,
                                  const std::vector<double>& reach)
{
    std::set<Triple> out;
    for (std::size_t i = 0; i < s.positions.size(); ++i)
    {
        for (std::size_t j = 0; j < s.positions.size(); ++j)
        {
            if (owner[i] == owner[j])
                continue;
            const double d2 = (s.positions[i] - s.positions[j]).squaredNorm();
            if (d2 < reach[j] * reach[j])
                out.emplace(owner[j], owner[i], s.gids[j]);
        }
    }
    return out;
}

/// Squared distance from x to the region of a cell (its box, open to infinity outwards on the
/// grid's faces), computed from the grid's lo, cell size and dims only.
double regionDistance2(const CellGrid& grid, int cell, const Vec3& x)
{
    const auto& dims = grid.dims();
    const int c[3] = {cell % dims[0], (cell / dims[0]) % dims[1], cell / (dims[0] * dims[1])};
    double d2 = 0.0;
    for (int d = 0; d < 3; ++d)
    {
        const double inf = std::numeric_limits<double>::infinity();
        const double lo = c[d] == 0 ? -inf : grid.lo()[d] + grid.cellSize() * c[d];
        const double hi = c[d] == dims[d] - 1 ? inf : grid.lo()[d] + grid.cellSize() * (c[d] + 1);
        const double gap = std::max({0.0, lo - x[d], x[d] - hi});
        d2 += gap * gap;
    }
    return d2;
}

TEST(HaloOwnership, EveryParticleOwnedOnceSortedByGid)
{
    const Scene s = randomScene(11);
    const CellGrid grid = makeGrid();
    for (const int parts : {2, 3, 4})
    {
        const auto cell_part = partitionFor(grid, s.positions, parts);
        const Ownership own(grid, cell_part, parts, s.positions, s.gids);
        std::multiset<GlobalId> all;
        for (int r = 0; r < parts; ++r)
        {
            const auto g = own.ownedGids(r);
            const auto idx = own.ownedIndices(r);
            ASSERT_EQ(g.size(), idx.size());
            EXPECT_GT(g.size(), 0u) << "parts " << parts << " rank " << r;
            EXPECT_TRUE(std::adjacent_find(g.begin(), g.end(), std::greater_equal<>()) == g.end())
                << "owned list not strictly ascending, rank " << r;
            for (std::size_t k = 0; k < g.size(); ++k)
            {
                EXPECT_EQ(s.gids[idx[k]], g[k]);
                const int cell = grid.cellOf(s.positions[idx[k]]);
                EXPECT_EQ(cell_part[static_cast<std::size_t>(cell)], r);
                EXPECT_EQ(own.ownerOfGid(g[k]), r);
                all.insert(g[k]);
            }
        }
        const std::multiset<GlobalId> expected(s.gids.begin(), s.gids.end());
        EXPECT_EQ(all, expected) << "owned lists must partition the particles, parts " << parts;
        EXPECT_EQ(own.ownerOfGid(0), -1); // gids start at 1
    }
}

TEST(HaloOwnership, RejectsBadInput)
{
    const CellGrid grid = makeGrid();
    const std::vector<int> cell_part(static_cast<std::size_t>(grid.numCells()), 0);
    const std::vector<Vec3> x = {Vec3(1, 1, 1), Vec3(2, 2, 2)};
    const std::vector<GlobalId> dup = {5, 5};
    EXPECT_THROW(Ownership(grid, cell_part, 1, x, dup), std::invalid_argument);
    const std::vector<GlobalId> ok = {5, 6};
    EXPECT_THROW(Ownership(grid, cell_part, 0, x, ok), std::invalid_argument);
    EXPECT_THROW(Ownership(grid, std::vector<int>(3, 0), 1, x, ok), std::invalid_argument);
    EXPECT_THROW(Ownership(2, std::vector<int>{0, 2}, ok), std::invalid_argument);
    const Ownership one(grid, cell_part, 1, x, ok);
    EXPECT_THROW(Halo(grid, cell_part, one, x, std::vector<double>{0.5, 1.5}),
                 std::invalid_argument); // reach above the cell size
    /// An ownership that does not follow the cells breaks the superset's premise.
    const Ownership split(2, std::vector<int>{0, 1}, ok);
    EXPECT_THROW(Halo(grid, cell_part, split, x), std::invalid_argument);
    EXPECT_NO_THROW(Halo(grid, cell_part, split, x, {}, HaloMethod::ParticlePairs));
}

/// (2) completeness against brute force, (3) no self ghosts, (4) soundness and size of the
/// superset, for a uniform reach and for a per-particle reach.
void checkHalo(bool per_particle_reach)
{
    const Scene s = randomScene(per_particle_reach ? 23 : 17);
    const CellGrid grid = makeGrid();
    std::vector<double> reach(kParticles, kRange);
    if (per_particle_reach)
    {
        std::mt19937_64 rng(5);
        std::uniform_real_distribution<double> u(0.3, kRange);
        for (double& r : reach)
            r = u(rng);
    }
    const std::vector<double> reach_arg = per_particle_reach ? reach : std::vector<double>{};
    for (const int parts : {2, 3, 4})
    {
        const auto cell_part = partitionFor(grid, s.positions, parts);
        const Ownership own(grid, cell_part, parts, s.positions, s.gids);
        const Halo superset(grid, cell_part, own, s.positions, reach_arg);
        const Halo exact(grid, cell_part, own, s.positions, reach_arg, HaloMethod::ParticlePairs);
        const auto brute = bruteForceGhosts(s, own.owners(), reach);
        const auto got_super = asSet(superset.lists());
        const auto got_exact = asSet(exact.lists());

        EXPECT_EQ(got_exact, brute) << "exact halo != brute force, parts " << parts;
        EXPECT_TRUE(std::includes(got_super.begin(), got_super.end(), brute.begin(), brute.end()))
            << "superset halo misses a brute-force ghost, parts " << parts;
        EXPECT_EQ(got_super.size(), superset.totalGhosts()); // no duplicates in the lists

        for (const auto& [from, to, gid] : got_super)
        {
            EXPECT_NE(from, to) << "gid " << gid << " is a ghost of its own rank";
            EXPECT_EQ(own.ownerOfGid(gid), from) << "gid " << gid << " sent by a non-owner";
        }
        /// Soundness: every superset ghost lies within its reach of some cell region of its
        /// destination (checked over ALL cells of the destination).
        std::vector<std::size_t> index_of_gid(3 * kParticles + 1, 0);
        for (std::size_t p = 0; p < kParticles; ++p)
            index_of_gid[s.gids[p]] = p;
        for (const auto& [from, to, gid] : got_super)
        {
            const std::size_t p = index_of_gid[gid];
            double best = std::numeric_limits<double>::infinity();
            for (int cell = 0; cell < grid.numCells(); ++cell)
                if (cell_part[static_cast<std::size_t>(cell)] == to)
                    best = std::min(best, regionDistance2(grid, cell, s.positions[p]));
            EXPECT_LT(best, reach[p] * reach[p] * (1.0 + 1e-9))
                << "gid " << gid << " is farther than its reach from every cell of rank " << to;
        }
        for (int r = 0; r < parts; ++r)
        {
            const auto g = superset.ghosts(r);
            EXPECT_TRUE(std::adjacent_find(g.begin(), g.end(), std::greater_equal<>()) == g.end());
            EXPECT_EQ(g.size(), superset.numGhosts(r));
            for (const int src : superset.lists().sources(r))
            {
                const auto e = superset.exports(src, r);
                EXPECT_TRUE(std::adjacent_find(e.begin(), e.end(), std::greater_equal<>()) ==
                            e.end());
                const auto idx = superset.exportIndices(src, r);
                for (std::size_t k = 0; k < e.size(); ++k)
                    EXPECT_EQ(s.gids[idx[k]], e[k]);
            }
            const double per_owned =
                static_cast<double>(superset.numGhosts(r)) / static_cast<double>(own.numOwned(r));
            const double over_exact =
                static_cast<double>(superset.numGhosts(r)) /
                static_cast<double>(std::max<std::size_t>(1, exact.numGhosts(r)));
            std::cout << "[halo] reach " << (per_particle_reach ? "per-particle" : "uniform")
                      << " parts " << parts << " rank " << r << ": owned " << own.numOwned(r)
                      << " ghosts(superset) " << superset.numGhosts(r) << " ghosts(exact) "
                      << exact.numGhosts(r) << " superset/owned " << per_owned << " superset/exact "
                      << over_exact << "\n";
            EXPECT_LE(per_owned, 1.0);
            /// Measured 1.8-3.0 (uniform) and 3.0-5.0 (per-particle reach 0.3-1 of the cell):
            /// the superset counts every particle near a cell of r, the exact list only those
            /// with a particle of r actually near, which at 2 particles per cell is sparse.
            EXPECT_LE(over_exact, per_particle_reach ? 6.0 : 3.5);
        }
    }
}

TEST(HaloGhosts, UniformReachMatchesBruteForce)
{
    checkHalo(false);
}

TEST(HaloGhosts, PerParticleReachMatchesBruteForce)
{
    checkHalo(true);
}

/// (5) Applying the migration plan to the old owned lists gives the new ones, for the same
/// partition and for a repartition; the new arrays are listed in a different order.
TEST(HaloMigration, PlanTurnsOldOwnedListsIntoNew)
{
    const Scene s = randomScene(31);
    const CellGrid grid = makeGrid();
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> step(-0.95 * kRange, 0.95 * kRange);
    Scene moved;
    std::vector<std::size_t> perm(kParticles);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::shuffle(perm.begin(), perm.end(), rng);
    for (const std::size_t p : perm)
    {
        moved.positions.push_back(s.positions[p] + Vec3(step(rng), step(rng), step(rng)));
        moved.gids.push_back(s.gids[p]);
    }
    for (const int parts : {2, 3, 4})
    {
        const auto old_part = partitionFor(grid, s.positions, parts);
        const Ownership before(grid, old_part, parts, s.positions, s.gids);
        for (const bool repartition : {false, true})
        {
            const auto new_part =
                repartition ? partitionFor(grid, moved.positions, parts) : old_part;
            const Ownership after(grid, new_part, parts, moved.positions, moved.gids);
            const MigrationPlan plan(before, after);
            std::size_t moved_count = 0;
            for (int r = 0; r < parts; ++r)
            {
                std::set<GlobalId> owned(before.ownedGids(r).begin(), before.ownedGids(r).end());
                for (int q = 0; q < parts; ++q)
                {
                    const auto out = plan.exports(r, q);
                    const auto in = plan.exports(q, r);
                    if (q == r)
                    {
                        EXPECT_TRUE(out.empty());
                        continue;
                    }
                    EXPECT_TRUE(std::adjacent_find(out.begin(), out.end(),
                                                   std::greater_equal<>()) == out.end());
                    const auto idx = plan.exportIndices(r, q);
                    for (std::size_t k = 0; k < out.size(); ++k)
                    {
                        EXPECT_EQ(s.gids[idx[k]], out[k]);
                        EXPECT_EQ(owned.erase(out[k]), 1u)
                            << "rank " << r << " exports gid " << out[k] << " it does not own";
                    }
                    moved_count += out.size();
                }
                for (int q = 0; q < parts; ++q)
                {
                    if (q == r)
                    {
                        continue;
                    }
                    for (const GlobalId g : plan.exports(q, r))
                    {
                        EXPECT_TRUE(owned.insert(g).second);
                    }
                }
                const std::vector<GlobalId> result(owned.begin(), owned.end());
                const std::vector<GlobalId> expected(after.ownedGids(r).begin(),
                                                     after.ownedGids(r).end());
                EXPECT_EQ(result, expected)
                    << "parts " << parts << " rank " << r << " repartition " << repartition;
            }
            EXPECT_EQ(moved_count, plan.numMoved());
            EXPECT_GT(plan.numMoved(), 0u);
            std::cout << "[halo] migration parts " << parts << " repartition " << repartition
                      << ": " << plan.numMoved() << " of " << kParticles << " move\n";
        }
    }
    /// A particle lost (or gained) between the two ownerships is an error, not a silent loss.
    const Ownership a(1, std::vector<int>{0, 0}, std::vector<GlobalId>{1, 2});
    const Ownership b(1, std::vector<int>{0, 0}, std::vector<GlobalId>{1, 3});
    const Ownership c(1, std::vector<int>{0}, std::vector<GlobalId>{1});
    const Ownership two(2, std::vector<int>{0, 1}, std::vector<GlobalId>{1, 2});
    EXPECT_THROW(MigrationPlan(a, b), std::invalid_argument);
    EXPECT_THROW(MigrationPlan(a, c), std::invalid_argument);
    EXPECT_THROW(MigrationPlan(c, a), std::invalid_argument);
    EXPECT_THROW(MigrationPlan(a, two), std::invalid_argument);
}

/// (6) Same input twice gives identical lists; the input order does not change any gid list.
TEST(HaloDeterminism, SameInputSameListsAnyInputOrder)
{
    const Scene s = randomScene(41);
    const CellGrid grid = makeGrid();
    Scene shuffled = s;
    std::vector<std::size_t> perm(kParticles);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::shuffle(perm.begin(), perm.end(), std::mt19937_64(3));
    for (std::size_t k = 0; k < kParticles; ++k)
    {
        shuffled.positions[k] = s.positions[perm[k]];
        shuffled.gids[k] = s.gids[perm[k]];
    }
    for (const int parts : {2, 3, 4})
    {
        const auto cell_part = partitionFor(grid, s.positions, parts);
        const Ownership o1(grid, cell_part, parts, s.positions, s.gids);
        const Ownership o2(grid, cell_part, parts, s.positions, s.gids);
        const Ownership o3(grid, cell_part, parts, shuffled.positions, shuffled.gids);
        const Halo h1(grid, cell_part, o1, s.positions);
        const Halo h2(grid, cell_part, o2, s.positions);
        const Halo h3(grid, cell_part, o3, shuffled.positions);
        EXPECT_TRUE(h1.lists() == h2.lists());
        EXPECT_EQ(asSet(h1.lists()), asSet(h3.lists()));
        for (int r = 0; r < parts; ++r)
        {
            const std::vector<GlobalId> a(o1.ownedGids(r).begin(), o1.ownedGids(r).end());
            const std::vector<GlobalId> c(o3.ownedGids(r).begin(), o3.ownedGids(r).end());
            EXPECT_EQ(a, c);
            for (int q = 0; q < parts; ++q)
            {
                const auto x = h1.exports(r, q);
                const auto y = h3.exports(r, q);
                EXPECT_TRUE(std::equal(x.begin(), x.end(), y.begin(), y.end()));
            }
        }
    }
}

} // namespace
