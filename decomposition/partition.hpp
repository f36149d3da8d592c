#pragma once
/// \file
/// Partition of the cell graph into one part per rank with METIS (METIS_PartGraphKway), and
/// the two numbers that judge a partition: the load imbalance and the edge cut.
///
/// No MPI here: the partition is a pure function of the graph, the part count and the
/// options, so every rank that calls it with the same global graph gets the same answer (or
/// one rank calls it and broadcasts the result).

#include "decomposition/cell_graph.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace stalkdem::decomposition
{

struct PartitionOptions
{
    /// Largest allowed work of a part over the mean work (METIS's ubvec / "ufactor"), > 1.
    double imbalance_tolerance = 1.05;
    /// METIS_OPTION_SEED: fixes METIS's random matching and refinement order, so that the
    /// same graph always gives the same partition.
    int seed = 1;
    /// Ask METIS for contiguous parts (METIS_OPTION_CONTIG). METIS refuses it for a
    /// disconnected graph; partitionCells() then retries without it (the cell graph of a
    /// full grid is always connected, so this is a safety net).
    bool contiguous = true;
};

/// What partitionCells() did, for logging (the repartition cost and quality).
struct PartitionReport
{
    /// Whether the parts were requested contiguous (false when METIS refused it, or parts==1).
    bool contiguous = false;
    /// Whether METIS was called (false for parts == 1).
    bool called_metis = false;
    /// The edge cut METIS reported (in the possibly scaled weights METIS was given).
    std::int64_t metis_edge_cut = 0;
    /// Whether the weights had to be scaled down to fit METIS's 32-bit sums.
    bool weights_scaled = false;
};

/// One part per cell, each in [0, parts). parts == 1 gives all zeros without calling METIS.
///
/// Part count and empty parts: parts may exceed the number of cells with nonzero work (a
/// crusher starts with all particles in the inlet): the result is still a valid partition,
/// but some parts may hold no work (and, when METIS leaves them so, no cell): loadImbalance()
/// then reports it and the caller decides whether to use coarser or finer cells. If all vertex
/// weights are zero (no particles), every cell counts as work 1, i.e. the space is cut
/// geometrically. parts must be in [1, numVertices()]: more parts than cells throws InputError (use
/// smaller cells, or fewer ranks); parts < 1 throws std::invalid_argument. A METIS failure throws
/// std::runtime_error.
///
/// Weights whose sums would overflow METIS's 32-bit idx_t are divided by a common factor
/// (rounding up, so nonzero weights stay nonzero); the report says so.
[[nodiscard]] std::vector<int> partitionCells(const CellGraph& graph, int parts,
                                              const PartitionOptions& options = {},
                                              PartitionReport* report = nullptr);

/// Work of each part: the sum of the vertex weights of its cells (size parts).
[[nodiscard]] std::vector<std::int64_t> partWork(const CellGraph& graph, std::span<const int> part,
                                                 int parts);

/// max / mean of the per-part work (1 = perfect balance). 1 for no work at all; the mean
/// counts every part, also empty ones.
[[nodiscard]] double loadImbalance(std::span<const std::int64_t> part_work);

/// Sum of the weights of the edges whose two cells are in different parts, each undirected
/// edge counted once.
[[nodiscard]] std::int64_t edgeCut(const CellGraph& graph, std::span<const int> part);

} // namespace stalkdem::decomposition
