/// \file
/// The cell graph and its METIS partition (decomposition/, issue 4). Expected values are
/// computed here independently of the code under test: neighbour counts from the grid
/// geometry (26 in the interior, 17 on a face, 11 on an edge, 7 at a corner), edge weights
/// from hand-placed particles and their distances, contiguity by a breadth-first search inside
/// each part, and the reference edge cut of a planar slab cut along the longest axis summed
/// here over cell pairs. Tolerances: work imbalance <= 1.10 (METIS is asked for 1.05, the
/// margin absorbs the granularity of whole cells); METIS edge cut <= 1.5 x the slab cut.

#include "decomposition/cell_graph.hpp"
#include "decomposition/partition.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <queue>
#include <random>
#include <vector>

namespace
{

using stalkdem::InputError;
using stalkdem::Vec3;
using namespace stalkdem::decomposition;

/// Particles on a simple cubic lattice: counts[d] points per axis from origin with spacing.
std::vector<Vec3> lattice(const Vec3& origin, std::array<int, 3> counts, double spacing)
{
    std::vector<Vec3> x;
    for (int k = 0; k < counts[2]; ++k)
    {
        for (int j = 0; j < counts[1]; ++j)
        {
            for (int i = 0; i < counts[0]; ++i)
            {
                x.emplace_back(origin + spacing * Vec3(i, j, k));
            }
        }
    }
    return x;
}

/// Whether the cells of every part form one connected set in the graph's adjacency.
bool partsContiguous(const CellGraph& graph, const std::vector<int>& part, int parts)
{
    const int n = graph.numVertices();
    for (int p = 0; p < parts; ++p)
    {
        std::vector<char> seen(static_cast<std::size_t>(n), 0);
        const auto first = std::find(part.begin(), part.end(), p);
        if (first == part.end())
        {
            continue; // an empty part is trivially contiguous
        }
        std::queue<int> todo;
        todo.push(static_cast<int>(first - part.begin()));
        seen[static_cast<std::size_t>(todo.front())] = 1;
        while (!todo.empty())
        {
            const int c = todo.front();
            todo.pop();
            for (auto e = graph.xadj()[static_cast<std::size_t>(c)];
                 e < graph.xadj()[static_cast<std::size_t>(c) + 1]; ++e)
            {
                const int d = graph.adjncy()[static_cast<std::size_t>(e)];
                if (part[static_cast<std::size_t>(d)] == p &&
                    seen[static_cast<std::size_t>(d)] == 0)
                {
                    seen[static_cast<std::size_t>(d)] = 1;
                    todo.push(d);
                }
            }
        }
        for (int c = 0; c < n; ++c)
        {
            if (part[static_cast<std::size_t>(c)] == p && seen[static_cast<std::size_t>(c)] == 0)
            {
                return false;
            }
        }
    }
    return true;
}

/// Edge cut summed here over all cell pairs within one cell of each other (|di|,|dj|,|dk| <=
/// 1), looking the weight up by edgeIndex: independent of edgeCut()'s CSR walk.
std::int64_t cutByPairs(const CellGraph& graph, const std::vector<int>& part)
{
    const CellGrid& g = graph.grid();
    std::int64_t cut = 0;
    for (int a = 0; a < g.numCells(); ++a)
    {
        for (int b = a + 1; b < g.numCells(); ++b)
        {
            const auto ca = g.coords(a);
            const auto cb = g.coords(b);
            if (std::abs(ca[0] - cb[0]) > 1 || std::abs(ca[1] - cb[1]) > 1 ||
                std::abs(ca[2] - cb[2]) > 1 ||
                part[static_cast<std::size_t>(a)] == part[static_cast<std::size_t>(b)])
            {
                continue;
            }
            const auto e = graph.edgeIndex(a, b);
            EXPECT_GE(e, 0) << a << " " << b;
            cut += graph.edgeWeights()[static_cast<std::size_t>(e)];
        }
    }
    return cut;
}

/// The slab partition along x (the longest axis in the tests): layer i goes to part
/// floor(i * parts / nx), the best planar cut for uniform work when parts divides nx.
std::vector<int> slabPartition(const CellGrid& g, int parts)
{
    std::vector<int> part(static_cast<std::size_t>(g.numCells()));
    for (int c = 0; c < g.numCells(); ++c)
    {
        part[static_cast<std::size_t>(c)] = g.coords(c)[0] * parts / g.dims()[0];
    }
    return part;
}

TEST(PartitionCellGrid, IndexingAndCellOfAtBoundaries)
{
    const CellGrid g(Vec3(0, 0, 0), Vec3(3.0, 2.0, 1.5), 0.5);
    // Exact multiples of the cell size: no extra layer from rounding.
    EXPECT_EQ(g.dims(), (std::array<int, 3>{6, 4, 3}));
    EXPECT_EQ(g.numCells(), 72);
    EXPECT_DOUBLE_EQ(g.cellSize(), 0.5);
    for (int c = 0; c < g.numCells(); ++c)
    {
        const auto ijk = g.coords(c);
        EXPECT_EQ(g.index(ijk[0], ijk[1], ijk[2]), c);
        // The centre of each cell maps back to it.
        EXPECT_EQ(g.cellOf(g.cellLo(c) + Vec3::Constant(0.25)), c);
    }
    EXPECT_EQ(g.index(1, 2, 1), 1 + 6 * (2 + 4 * 1)); // x fastest
    EXPECT_EQ(g.cellOf(Vec3(0, 0, 0)), 0);
    // The upper corner itself lies on the grid's outer face: clamped into the last cell.
    EXPECT_EQ(g.cellOf(Vec3(3.0, 2.0, 1.5)), g.numCells() - 1);
    // A point exactly on an inner face belongs to the upper cell.
    EXPECT_EQ(g.cellOf(Vec3(0.5, 0.1, 0.1)), g.index(1, 0, 0));
    EXPECT_EQ(g.cellOf(Vec3(0.4999, 0.1, 0.1)), g.index(0, 0, 0));
    // Outside the box: clamped into the edge cells, also for huge coordinates.
    EXPECT_EQ(g.cellOf(Vec3(-1.0, -5.0, -1e300)), 0);
    EXPECT_EQ(g.cellOf(Vec3(1e300, 1.2, 7.0)), g.index(5, 2, 2));
    EXPECT_EQ(g.cellOf(Vec3(1.2, -0.1, 0.7)), g.index(2, 0, 1));

    // A box that is not a multiple of the cell: cubic cells, the grid reaches past hi.
    const CellGrid h(Vec3(-1, 0, 0), Vec3(0.1, 0.0, 2.0), 0.5);
    EXPECT_EQ(h.dims(), (std::array<int, 3>{3, 1, 4}));
    EXPECT_NEAR(h.hi()[0], 0.5, 1e-12);
    EXPECT_NEAR(h.hi()[1], 0.5, 1e-12);
    // A coarser cell than the range on request; never finer.
    EXPECT_DOUBLE_EQ(CellGrid(Vec3(0, 0, 0), Vec3(4, 4, 4), 0.5, 2.0).cellSize(), 2.0);
    EXPECT_DOUBLE_EQ(CellGrid(Vec3(0, 0, 0), Vec3(4, 4, 4), 0.5, 0.1).cellSize(), 0.5);

    EXPECT_THROW(CellGrid(Vec3(0, 0, 0), Vec3(1, 1, 1), 0.0), InputError);
    EXPECT_THROW(CellGrid(Vec3(0, 0, 0), Vec3(1, -1, 1), 0.1), InputError);
    EXPECT_THROW(CellGrid(Vec3(0, 0, 0), Vec3(1e6, 1e6, 1e6), 1e-3), InputError);
}

TEST(PartitionCellGraph, CsrSymmetricNoSelfLoopsNeighbourCounts)
{
    const CellGrid g(Vec3(0, 0, 0), Vec3(5, 4, 3), 1.0);
    CellGraph graph(g);
    ASSERT_EQ(graph.xadj().size(), static_cast<std::size_t>(g.numCells()) + 1);
    EXPECT_EQ(graph.xadj().front(), 0);
    EXPECT_EQ(graph.xadj().back(), graph.numDirectedEdges());
    EXPECT_EQ(graph.edgeWeights().size(), graph.adjncy().size());

    // Random particles so that the symmetry of the weights is tested, not only of topology.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(-0.2, 5.2), uy(0, 4), uz(0, 3);
    std::vector<Vec3> x(3000);
    for (auto& p : x)
    {
        p = Vec3(ux(rng), uy(rng), uz(rng));
    }
    graph.setEdgeWeightsFromParticles(x);

    std::int64_t expected_edges = 0;
    for (int c = 0; c < g.numCells(); ++c)
    {
        const auto ijk = g.coords(c);
        // Neighbours per axis: 3 positions minus those outside the grid.
        int count = 1;
        int boundary_axes = 0;
        for (int d = 0; d < 3; ++d)
        {
            const int per_axis = 3 - (ijk[d] == 0 ? 1 : 0) - (ijk[d] == g.dims()[d] - 1 ? 1 : 0);
            count *= per_axis;
            boundary_axes += per_axis == 2 ? 1 : 0;
        }
        --count; // not itself
        const int degree = static_cast<int>(graph.xadj()[static_cast<std::size_t>(c) + 1] -
                                            graph.xadj()[static_cast<std::size_t>(c)]);
        EXPECT_EQ(degree, count) << "cell " << c;
        // 26 interior, 17 on a face, 11 on an edge, 7 at a corner.
        const int by_kind[] = {26, 17, 11, 7};
        EXPECT_EQ(degree, by_kind[boundary_axes]) << "cell " << c;
        expected_edges += count;
        int previous = -1;
        for (auto e = graph.xadj()[static_cast<std::size_t>(c)];
             e < graph.xadj()[static_cast<std::size_t>(c) + 1]; ++e)
        {
            const int d = graph.adjncy()[static_cast<std::size_t>(e)];
            EXPECT_NE(d, c) << "self-loop";
            EXPECT_GT(d, previous) << "neighbours sorted, no duplicates";
            previous = d;
            const auto back = graph.edgeIndex(d, c);
            ASSERT_GE(back, 0) << "missing reverse edge " << d << "->" << c;
            EXPECT_EQ(graph.edgeWeights()[static_cast<std::size_t>(e)],
                      graph.edgeWeights()[static_cast<std::size_t>(back)]);
            EXPECT_GE(graph.edgeWeights()[static_cast<std::size_t>(e)], 1);
        }
    }
    EXPECT_EQ(graph.numDirectedEdges(), expected_edges);
    EXPECT_EQ(graph.edgeIndex(0, g.index(2, 0, 0)), -1); // two cells apart: no edge

    // A single layer: interior cells have the 8 in-plane neighbours.
    const CellGraph flat(CellGrid(Vec3(0, 0, 0), Vec3(4, 4, 0), 1.0));
    const int centre = flat.grid().index(1, 1, 0);
    EXPECT_EQ(flat.xadj()[static_cast<std::size_t>(centre) + 1] -
                  flat.xadj()[static_cast<std::size_t>(centre)],
              8);
}

TEST(PartitionCellGraph, WeightsFromHandPlacedParticles)
{
    // 2 x 2 x 1 cells of edge 1, interaction range 0.3.
    const CellGrid g(Vec3(0, 0, 0), Vec3(2, 2, 1), 0.3, 1.0);
    ASSERT_EQ(g.dims(), (std::array<int, 3>{2, 2, 1}));
    const int c00 = g.index(0, 0, 0);
    const int c10 = g.index(1, 0, 0);
    const int c01 = g.index(0, 1, 0);
    const int c11 = g.index(1, 1, 0);
    const std::vector<Vec3> x = {
        Vec3(0.9, 0.5, 0.5),   // 0.1 from c10 (near), 0.5 from c01 (far)
        Vec3(0.5, 0.5, 0.5),   // far from every neighbour
        Vec3(0.8, 0.8, 0.5),   // 0.2 from c10 and c01; sqrt(0.08)=0.283 < 0.3 from c11
        Vec3(0.75, 0.75, 0.5), // 0.25 from c10 and c01; sqrt(0.125)=0.354 > 0.3 from c11
        Vec3(1.05, 0.5, 0.5),  // in c10, 0.05 from c00
        Vec3(3.0, 0.5, 0.5),   // outside the grid: clamped into c10, 2.0 from c00 (far)
    };
    const std::vector<std::int64_t> work = {3, 1, 2, 5, 4, 7};
    const CellGraph graph = makeCellGraph(g, x, work);
    const auto weight = [&](int a, int b)
    { return graph.edgeWeights()[static_cast<std::size_t>(graph.edgeIndex(a, b))]; };
    // c00 <-> c10: particles 0, 2, 3 (from c00) and 4 (from c10), plus 1.
    EXPECT_EQ(weight(c00, c10), 3 + 1 + 1);
    // c00 <-> c01: particles 2 and 3, plus 1.
    EXPECT_EQ(weight(c00, c01), 2 + 1);
    // c00 <-> c11 (edge neighbour): particle 2 only, plus 1.
    EXPECT_EQ(weight(c00, c11), 1 + 1);
    // c10 <-> c01 (edge neighbour): particle 4 is 0.05 from the x face but 0.5 below c01.
    EXPECT_EQ(weight(c10, c01), 1);
    EXPECT_EQ(weight(c10, c11), 1);
    EXPECT_EQ(weight(c01, c11), 1);

    EXPECT_EQ(graph.vertexWeights()[static_cast<std::size_t>(c00)], 3 + 1 + 2 + 5);
    EXPECT_EQ(graph.vertexWeights()[static_cast<std::size_t>(c10)], 4 + 7);
    EXPECT_EQ(graph.vertexWeights()[static_cast<std::size_t>(c01)], 0);

    // Without work counts, one per particle.
    CellGraph counted(g);
    counted.setWorkFromParticles(x);
    EXPECT_EQ(counted.vertexWeights()[static_cast<std::size_t>(c00)], 4);
    EXPECT_EQ(counted.vertexWeights()[static_cast<std::size_t>(c10)], 2);

    EXPECT_THROW(counted.setWorkFromParticles(x, std::vector<std::int64_t>{1, 2}),
                 std::invalid_argument);
    EXPECT_THROW(counted.setVertexWeights({1, 2, 3}), std::invalid_argument);
    EXPECT_THROW(counted.setVertexWeights({1, -2, 3, 4}), std::invalid_argument);
}

/// A uniform block: 12 x 8 x 6 cells of edge 1 (range 0.8), 8 particles per cell on a
/// lattice of spacing 0.5 offset by 0.25 from the faces, work 1 + 6 contacts per particle.
struct UniformBlock
{
    CellGrid grid{Vec3(0, 0, 0), Vec3(12, 8, 6), 0.8, 1.0};
    std::vector<Vec3> x = lattice(Vec3::Constant(0.25), {24, 16, 12}, 0.5);
    std::vector<std::int64_t> work = std::vector<std::int64_t>(x.size(), 7);
    CellGraph graph = makeCellGraph(grid, x, work);
};

class PartitionUniform : public ::testing::TestWithParam<int>
{
};

TEST_P(PartitionUniform, BalancedContiguousDeterministicAndCheap)
{
    const int parts = GetParam();
    const UniformBlock block;
    const CellGraph& graph = block.graph;
    ASSERT_EQ(graph.grid().dims(), (std::array<int, 3>{12, 8, 6}));

    PartitionReport report;
    const auto part = partitionCells(graph, parts, {}, &report);
    ASSERT_EQ(part.size(), static_cast<std::size_t>(graph.numVertices()));
    for (const int p : part)
    {
        ASSERT_GE(p, 0);
        ASSERT_LT(p, parts);
    }
    EXPECT_TRUE(report.called_metis);
    EXPECT_FALSE(report.weights_scaled);

    // Work per part summed here from the particles: 7 per particle in the part's cells.
    std::vector<std::int64_t> work(static_cast<std::size_t>(parts), 0);
    for (const Vec3& p : block.x)
    {
        work[static_cast<std::size_t>(part[static_cast<std::size_t>(block.grid.cellOf(p))])] += 7;
    }
    EXPECT_EQ(work, partWork(graph, part, parts));
    const double mean = 7.0 * static_cast<double>(block.x.size()) / parts;
    const double imbalance =
        static_cast<double>(*std::max_element(work.begin(), work.end())) / mean;
    EXPECT_NEAR(loadImbalance(work), imbalance, 1e-12);
    EXPECT_LE(imbalance, 1.10);

    // Same input -> same output, also from a graph rebuilt from scratch.
    EXPECT_EQ(part, partitionCells(graph, parts));
    EXPECT_EQ(part, partitionCells(UniformBlock().graph, parts));

    // The full grid is connected, so METIS_OPTION_CONTIG applies and must hold.
    EXPECT_TRUE(report.contiguous);
    EXPECT_TRUE(partsContiguous(graph, part, parts));

    const std::int64_t cut = cutByPairs(graph, part);
    EXPECT_EQ(cut, edgeCut(graph, part));
    EXPECT_EQ(cut, report.metis_edge_cut);
    const std::int64_t slab_cut = cutByPairs(graph, slabPartition(block.grid, parts));
    const double ratio = static_cast<double>(cut) / static_cast<double>(slab_cut);
    EXPECT_LE(ratio, 1.5);
    std::cout << "uniform block, " << parts << " parts: imbalance " << imbalance << ", edge cut "
              << cut << " vs slab " << slab_cut << " (ratio " << ratio << ")\n";
}

INSTANTIATE_TEST_SUITE_P(Parts, PartitionUniform, ::testing::Values(2, 3, 4));

class PartitionCrusher : public ::testing::TestWithParam<int>
{
};

TEST_P(PartitionCrusher, AllParticlesAtTheInletStillBalanced)
{
    // A crusher at the start of a run: 16^3 cells, particles only in the 6^3-cell corner
    // (the inlet); the other 3880 cells have zero work. Work 1 + 6 contacts per particle.
    const int parts = GetParam();
    const CellGrid grid(Vec3(0, 0, 0), Vec3(16, 16, 16), 0.8, 1.0);
    const auto x = lattice(Vec3::Constant(0.25), {12, 12, 12}, 0.5);
    const std::vector<std::int64_t> work(x.size(), 7);
    const CellGraph graph = makeCellGraph(grid, x, work);
    const auto zero_cells =
        std::count(graph.vertexWeights().begin(), graph.vertexWeights().end(), std::int64_t{0});
    ASSERT_EQ(zero_cells, 16 * 16 * 16 - 6 * 6 * 6);

    PartitionReport report;
    const auto part = partitionCells(graph, parts, {}, &report);
    std::vector<std::int64_t> per_part(static_cast<std::size_t>(parts), 0);
    for (const Vec3& p : x)
    {
        const int owner = part[static_cast<std::size_t>(grid.cellOf(p))];
        ASSERT_GE(owner, 0);
        ASSERT_LT(owner, parts);
        per_part[static_cast<std::size_t>(owner)] += 7;
    }
    const double mean = 7.0 * static_cast<double>(x.size()) / parts;
    const double imbalance =
        static_cast<double>(*std::max_element(per_part.begin(), per_part.end())) / mean;
    EXPECT_LE(imbalance, 1.10);
    EXPECT_EQ(part, partitionCells(graph, parts));
    if (report.contiguous)
    {
        EXPECT_TRUE(partsContiguous(graph, part, parts));
    }
    std::cout << "crusher inlet, " << parts << " parts: imbalance " << imbalance << ", contiguous "
              << report.contiguous << ", edge cut " << edgeCut(graph, part) << "\n";
}

INSTANTIATE_TEST_SUITE_P(Parts, PartitionCrusher, ::testing::Values(2, 3, 4));

TEST(PartitionTrivial, OnePartIsAllZerosWithoutMetis)
{
    const UniformBlock block;
    PartitionReport report;
    const auto part = partitionCells(block.graph, 1, {}, &report);
    EXPECT_EQ(part, std::vector<int>(static_cast<std::size_t>(block.graph.numVertices()), 0));
    EXPECT_FALSE(report.called_metis);
    EXPECT_EQ(edgeCut(block.graph, part), 0);
    EXPECT_DOUBLE_EQ(loadImbalance(partWork(block.graph, part, 1)), 1.0);
}

TEST(PartitionTrivial, MorePartsThanWorkingCellsIsValidMoreThanCellsIsAnError)
{
    // 4 x 4 x 1 cells, work in only two of them: 4 parts is a valid partition with empty
    // parts (the documented choice), 17 parts is an InputError, 0 parts invalid_argument.
    const CellGrid g(Vec3(0, 0, 0), Vec3(4, 4, 1), 1.0);
    CellGraph graph(g);
    std::vector<std::int64_t> w(static_cast<std::size_t>(g.numCells()), 0);
    w[0] = 10;
    w[15] = 10;
    graph.setVertexWeights(w);
    const auto part = partitionCells(graph, 4);
    ASSERT_EQ(part.size(), 16u);
    for (const int p : part)
    {
        EXPECT_GE(p, 0);
        EXPECT_LT(p, 4);
    }
    const auto work = partWork(graph, part, 4);
    // Two working cells over four parts: at best two parts hold 10 each, mean 5.
    EXPECT_GE(loadImbalance(work), 2.0 - 1e-12);
    EXPECT_THROW((void)partitionCells(graph, 17), InputError);
    EXPECT_THROW((void)partitionCells(graph, 0), std::invalid_argument);

    // No work at all: a geometric cut of unit-weight cells, balanced in cell count.
    const CellGraph empty(g);
    const auto geometric = partitionCells(empty, 4);
    std::vector<int> cells(4, 0);
    for (const int p : geometric)
    {
        ASSERT_GE(p, 0);
        ASSERT_LT(p, 4);
        ++cells[static_cast<std::size_t>(p)];
    }
    EXPECT_EQ(cells, (std::vector<int>{4, 4, 4, 4}));
}

TEST(PartitionTrivial, LoadImbalanceIsMaxOverMean)
{
    const std::vector<std::int64_t> w = {10, 20, 30};
    EXPECT_DOUBLE_EQ(loadImbalance(w), 30.0 / 20.0);
    EXPECT_DOUBLE_EQ(loadImbalance(std::vector<std::int64_t>{5, 5}), 1.0);
    EXPECT_DOUBLE_EQ(loadImbalance(std::vector<std::int64_t>{0, 0}), 1.0);
    EXPECT_DOUBLE_EQ(loadImbalance(std::vector<std::int64_t>{8, 0, 0, 0}), 4.0);
}

} // namespace
