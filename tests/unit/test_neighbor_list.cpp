/// \file
/// Cell/Verlet neighbour list (neighbor/neighbor_list.hpp): the pairs it finds equal an O(n^2)
/// search written here (and bruteForcePairs), the skin/2 rebuild rule and the promise it
/// stands for (no contact missed between rebuilds), and the Incidence rows (sorted by partner
/// gid, every pair exactly twice, once per end).

#include "neighbor/neighbor_list.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <set>
#include <utility>
#include <vector>

namespace
{

using stalkdem::bruteForcePairs;
using stalkdem::GlobalId;
using stalkdem::IndexPair;
using stalkdem::NeighborList;
using stalkdem::ParticleStore;
using stalkdem::Vec3;

using GidPair = std::pair<GlobalId, GlobalId>;

/// `n` polydisperse spheres (radii uniform in [r_min, r_max]) placed uniformly at random in a
/// cube of edge `box` (overlaps allowed: only geometry matters here). Global ids are a
/// shuffled, gapped sequence so that local index order and gid order differ.
ParticleStore randomParticles(std::size_t n, double box, double r_min, double r_max,
                              std::uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(0.0, box), ur(r_min, r_max);
    std::vector<GlobalId> ids(n);
    for (std::size_t i = 0; i < n; ++i)
        ids[i] = 3 * i + 7;
    std::shuffle(ids.begin(), ids.end(), rng);
    ParticleStore p;
    for (std::size_t i = 0; i < n; ++i)
    {
        const double r = ur(rng);
        const Vec3 x(ux(rng), ux(rng), ux(rng));
        p.add(ids[i], 0, r, 1000.0, 1e9, 0.3, x);
    }
    return p;
}

/// Independent reference: every unordered pair with centre distance < r_i + r_j + skin.
std::set<GidPair> referencePairs(const ParticleStore& p, double skin)
{
    std::set<GidPair> out;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j)
            if ((p.position[i] - p.position[j]).norm() < p.radius[i] + p.radius[j] + skin)
                out.insert({std::min(p.gid[i], p.gid[j]), std::max(p.gid[i], p.gid[j])});
    return out;
}

/// The pairs as a set of gid pairs; fails the test if a pair is listed twice or is not
/// ordered gid[a] < gid[b].
std::set<GidPair> asGidSet(const std::vector<IndexPair>& pairs, const ParticleStore& p)
{
    std::set<GidPair> out;
    for (const IndexPair& pr : pairs)
    {
        EXPECT_LT(p.gid[pr.a], p.gid[pr.b]) << "pair not ordered by gid";
        EXPECT_TRUE(out.insert({p.gid[pr.a], p.gid[pr.b]}).second) << "pair listed twice";
    }
    return out;
}

TEST(NeighborList, PolydisperseRandomMatchesBruteForce)
{
    // 600 spheres of radius 0.5..2 mm in a 30 mm box: a few thousand candidate pairs, with
    // the cell edge set by the largest sphere so small ones share cells.
    for (std::uint64_t seed : {1u, 2u, 3u})
    {
        const ParticleStore p = randomParticles(600, 0.030, 0.5e-3, 2.0e-3, seed);
        const double skin = 0.3e-3;
        NeighborList nl;
        nl.build(p, skin);
        const auto want = referencePairs(p, skin);
        ASSERT_GT(want.size(), 500u) << "test setup too sparse to mean anything";
        EXPECT_EQ(asGidSet(nl.pairs(), p), want) << "seed " << seed;
        EXPECT_EQ(asGidSet(bruteForcePairs(p, skin), p), want) << "seed " << seed;
        EXPECT_EQ(nl.builds(), 1u);
    }
}

/// A particle far away (and one a thousand kilometres away, past the key's 21 bits per axis
/// at this edge, which doubles the edge) must not change the pairs.
TEST(NeighborList, FarParticleDoesNotLosePairs)
{
    ParticleStore p = randomParticles(300, 0.020, 0.5e-3, 1.5e-3, 11);
    p.add(100000, 0, 1e-3, 1000.0, 1e9, 0.3, Vec3(50.0, -20.0, 7.0));
    p.add(100003, 0, 1e-3, 1000.0, 1e9, 0.3, Vec3(1e6, 3.0, -2.0));
    const double skin = 0.2e-3;
    NeighborList nl;
    nl.build(p, skin);
    EXPECT_EQ(asGidSet(nl.pairs(), p), referencePairs(p, skin));
}

/// The cost that made the crusher's neighbour build 40 % of its step: a thin dense rod 0.8 m
/// long and two particles thrown metres away. The cells stay at the reach (the sparse form
/// stores occupied cells only), so the candidates per particle stay what the rod's packing
/// gives. The dense grid capped at 8 cells per particle, used before for every build, had
/// cells of 0.17 m here (58 times the reach) and tested 27 M candidates.
TEST(NeighborList, SparseParticlesKeepCellsAtTheReach)
{
    ParticleStore p;
    const double r = 1e-3, reach = 3 * r; // edge 2 r + skin, skin = r
    GlobalId id = 0;
    for (int k = 0; k < 400; ++k) // a rod of 2 mm spheres, 5 x 5 per layer, 0.8 m long
        for (int i = 0; i < 5; ++i)
            for (int j = 0; j < 5; ++j)
                p.add(id++, 0, r, 1000.0, 1e9, 0.3, Vec3(2 * r * i, 2 * r * j, 2 * r * k));
    p.add(id++, 0, r, 1000.0, 1e9, 0.3, Vec3(3.0, -2.0, 7.0));
    p.add(id++, 0, r, 1000.0, 1e9, 0.3, Vec3(-3.0, 2.5, -0.5));
    const stalkdem::CellGrid grid(p.position, p.size(), reach);
    EXPECT_FALSE(grid.dense()); // a grid over the bounding box would need 10^10 cells
    EXPECT_DOUBLE_EQ(grid.edge(), reach);
    std::size_t candidates = 0;
    grid.forEachCandidate([&](std::uint32_t, std::uint32_t) { ++candidates; });
    // Each particle meets at most the 26 neighbour cells' and its own cell's particles once
    // per pair: 2 x 2 x 2 = 8 lattice sites per 3 mm cell at most, so < 27 * 8 / 2 per particle.
    EXPECT_LT(static_cast<double>(candidates), 27.0 * 8.0 / 2.0 * static_cast<double>(p.size()));
    EXPECT_GT(candidates, p.size()); // and it does find the rod's neighbours
    NeighborList nl;
    nl.build(p, r);
    EXPECT_EQ(asGidSet(nl.pairs(), p), referencePairs(p, r));
}

/// pairsWithin (used for bond formation with contact radii) against the reference with the
/// reach in place of r + skin/2.
TEST(NeighborList, PairsWithinMatchesBruteForce)
{
    const ParticleStore p = randomParticles(400, 0.025, 0.5e-3, 2.0e-3, 5);
    auto reach = [&](std::uint32_t i) { return 1.5 * p.radius[i]; };
    double max_reach = 0;
    for (std::uint32_t i = 0; i < p.size(); ++i)
        max_reach = std::max(max_reach, reach(i));
    std::set<GidPair> want;
    for (std::uint32_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j = i + 1; j < p.size(); ++j)
            if ((p.position[i] - p.position[j]).norm() < reach(i) + reach(j))
                want.insert({std::min(p.gid[i], p.gid[j]), std::max(p.gid[i], p.gid[j])});
    ASSERT_GT(want.size(), 100u);
    EXPECT_EQ(asGidSet(stalkdem::pairsWithin(p, reach, max_reach), p), want);
}

/// Rebuild rule: no rebuild while every particle has moved less than skin/2 since the last
/// build (here 0.45 skin, every particle in a random direction), a rebuild as soon as one has
/// moved more (0.55 skin). While no rebuild is needed, every pair that overlaps at the moved
/// positions is already in the list: the guarantee that makes the skin/2 rule correct.
TEST(NeighborList, RebuildAfterHalfSkin)
{
    ParticleStore p = randomParticles(500, 0.025, 0.5e-3, 2.0e-3, 21);
    const double skin = 0.4e-3;
    NeighborList nl;
    EXPECT_TRUE(nl.needsRebuild(p)) << "a list never built must need a build";
    nl.build(p, skin);
    EXPECT_FALSE(nl.needsRebuild(p));

    const ParticleStore start = p;
    std::mt19937_64 rng(4);
    std::normal_distribution<double> g(0.0, 1.0);
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        const Vec3 dir = Vec3(g(rng), g(rng), g(rng)).normalized();
        p.position[i] += 0.45 * skin * dir;
    }
    EXPECT_FALSE(nl.needsRebuild(p)) << "all moves < skin/2";
    const auto listed = asGidSet(nl.pairs(), p);
    std::size_t overlaps = 0;
    for (const GidPair& pr : referencePairs(p, 0.0))
    {
        ++overlaps;
        EXPECT_TRUE(listed.count(pr)) << "overlapping pair " << pr.first << "-" << pr.second
                                      << " missing from the list between rebuilds";
    }
    EXPECT_GT(overlaps, 50u);

    // One particle further than skin/2 from where it was at the build.
    p = start;
    p.position[123] += Vec3(0.0, 0.55 * skin, 0.0);
    EXPECT_TRUE(nl.needsRebuild(p)) << "a move > skin/2 must trigger a rebuild";
    nl.build(p, skin);
    EXPECT_FALSE(nl.needsRebuild(p));
    EXPECT_EQ(nl.builds(), 2u);
    EXPECT_EQ(asGidSet(nl.pairs(), p), referencePairs(p, skin));

    // A changed particle count (e.g. ghosts arrived) forces a rebuild too.
    p.add(999999, 0, 1e-3, 1000.0, 1e9, 0.3, Vec3(0.1, 0.1, 0.1));
    EXPECT_TRUE(nl.needsRebuild(p));
}

/// Incidence: each particle's row lists exactly the pairs that touch it, sorted by the
/// partner's gid; each pair index appears exactly twice in all rows, once flagged as end a
/// (bit 0 clear) in a's row and once as end b (bit 0 set) in b's row.
TEST(NeighborList, IncidenceRowsSortedAndEachPairTwice)
{
    const ParticleStore p = randomParticles(500, 0.025, 0.5e-3, 2.0e-3, 8);
    NeighborList nl;
    nl.build(p, 0.3e-3);
    const auto& pairs = nl.pairs();
    const auto& inc = nl.incidence();
    const std::size_t n = p.size();
    ASSERT_EQ(inc.offset.size(), n + 1);
    EXPECT_EQ(inc.offset.front(), 0u);
    ASSERT_EQ(inc.offset.back(), 2 * pairs.size());
    ASSERT_EQ(inc.entry.size(), 2 * pairs.size());

    std::vector<int> seen_a(pairs.size(), 0), seen_b(pairs.size(), 0);
    for (std::size_t i = 0; i < n; ++i)
    {
        ASSERT_LE(inc.offset[i], inc.offset[i + 1]);
        GlobalId previous = 0;
        bool first = true;
        for (std::uint32_t e = inc.offset[i]; e < inc.offset[i + 1]; ++e)
        {
            const std::uint32_t k = inc.entry[e] >> 1;
            const bool is_b = (inc.entry[e] & 1u) != 0;
            ASSERT_LT(k, pairs.size());
            const IndexPair& pr = pairs[k];
            EXPECT_EQ(is_b ? pr.b : pr.a, i) << "entry in the row of a particle it does not touch";
            const GlobalId partner = p.gid[is_b ? pr.a : pr.b];
            if (!first)
            {
                EXPECT_LT(previous, partner) << "row " << i << " not sorted by partner gid";
            }
            previous = partner;
            first = false;
            ++(is_b ? seen_b : seen_a)[k];
        }
    }
    for (std::size_t k = 0; k < pairs.size(); ++k)
    {
        EXPECT_EQ(seen_a[k], 1) << "pair " << k;
        EXPECT_EQ(seen_b[k], 1) << "pair " << k;
    }
}

/// Incidence::build on its own, with a hand-made pair list in an order that is not sorted:
/// particle gids {40, 10, 30, 20}; pairs (local) 0-1, 2-0, 3-0, 1-2 (as (a, b) with
/// gid[a] < gid[b]: (1,0), (2,0), (3,0), (1,2)). Row of particle 0 (gid 40) must list the
/// partners in gid order 10, 20, 30 = pair indices 0, 2, 1.
TEST(NeighborList, IncidenceHandExample)
{
    const std::vector<GlobalId> gid{40, 10, 30, 20};
    const std::vector<IndexPair> pairs{{1, 0}, {2, 0}, {3, 0}, {1, 2}};
    stalkdem::Incidence inc;
    inc.build(pairs, gid.size(), gid);
    ASSERT_EQ(inc.offset, (std::vector<std::uint32_t>{0, 3, 5, 7, 8}));
    // particle 0 is end b of pairs 0, 1, 2; sorted partners gid 10 (pair 0), 20 (pair 2),
    // 30 (pair 1)
    EXPECT_EQ(inc.entry[0], (0u << 1) | 1u);
    EXPECT_EQ(inc.entry[1], (2u << 1) | 1u);
    EXPECT_EQ(inc.entry[2], (1u << 1) | 1u);
    // particle 1 (gid 10) is end a of pairs 0 (partner 40) and 3 (partner 30): 3 first
    EXPECT_EQ(inc.entry[3], 3u << 1);
    EXPECT_EQ(inc.entry[4], 0u << 1);
    // particle 2 (gid 30): end b of pair 3 (partner 10), end a of pair 1 (partner 40)
    EXPECT_EQ(inc.entry[5], (3u << 1) | 1u);
    EXPECT_EQ(inc.entry[6], 1u << 1);
    // particle 3 (gid 20): end a of pair 2 (partner 40)
    EXPECT_EQ(inc.entry[7], 2u << 1);
}

} // namespace
