#pragma once
/// \file
/// Ghost (halo) export lists (issue 4): for each owner rank and each destination rank, the
/// particles of the owner that the destination needs a copy of, sorted by global id.
///
/// No MPI here, in the style of Cabana's Halo: a pure function of global input (all
/// positions, the cell partition and the ownership) that says who sends what to whom; the
/// caller packs and communicates, and can test the lists serially against brute force.
///
/// Reach: particle j must be visible on every other rank that has a particle within reach_j
/// of it. reach_j is the interaction range of the grid (largest contact or bond reach plus the
/// Verlet skin) unless a per-particle reach is given (for example radius_j + largest radius +
/// skin, for polydisperse packings). Every reach must be <= the cell size: then a particle
/// can only be needed by the owners of the cells within one cell layer of its own (its
/// 26-neighbourhood), which is what makes the lists cheap to compute.

#include "core/types.hpp"
#include "decomposition/cell_graph.hpp"
#include "decomposition/ownership.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace stalkdem::decomposition
{

enum class HaloMethod
{
    /// Production: j goes to every rank r != owner(j) that owns a cell of j's 26-neighbourhood
    /// whose region lies within reach_j of x_j. The region of a cell is its box, extended to
    /// infinity outwards on the faces of the grid (so that it holds every position cellOf()
    /// clamps into it). Since every particle of r lies in a region of r, this is a SUPERSET of
    /// the ParticlePairs lists: it needs no particle of r to be near, and it stays valid while
    /// the particles of r move inside their cells (no rebuild when only r's particles move).
    /// Distances are compared with a relative slack of 1e-12 on reach^2 so that rounding
    /// cannot drop a pair that ParticlePairs keeps.
    CellRegions,
    /// Exact: j goes to every rank r != owner(j) that owns a particle i with
    /// |x_i - x_j| < reach_j. The reference the superset is measured against (and a smaller
    /// halo where it matters); the ownership need not follow the cells.
    ParticlePairs,
};

/// The ghost export lists: exports(owner, dest) = the gids owned by `owner` that `dest` needs
/// as ghosts, sorted ascending. A particle never appears in its own rank's lists; it may
/// appear in the lists of several destinations (near an edge or corner of a part).
class Halo
{
  public:
    /// positions and reach are indexed like the ownership's input arrays. An empty reach
    /// means grid.interactionRange() for every particle.
    /// Throws std::invalid_argument if sizes differ (positions vs ownership, reach vs
    /// positions, cell_part vs the grid), a reach is negative, not finite or above
    /// grid.cellSize(), a cell part is outside [0, ranks), or (CellRegions only) a particle's
    /// owner is not the part of its cell.
    Halo(const CellGrid& grid, std::span<const int> cell_part, const Ownership& ownership,
         std::span<const Vec3> positions, std::span<const double> reach = {},
         HaloMethod method = HaloMethod::CellRegions);

    [[nodiscard]] int ranks() const { return ranks_; }
    [[nodiscard]] HaloMethod method() const { return method_; }
    /// Gids of `owner` that `dest` needs, sorted.
    [[nodiscard]] std::span<const GlobalId> exports(int owner, int dest) const
    {
        return lists_.gids(owner, dest);
    }
    /// Input indices of exports(owner, dest), same order (for packing on the owner).
    [[nodiscard]] std::span<const std::size_t> exportIndices(int owner, int dest) const
    {
        return lists_.indices(owner, dest);
    }
    /// All ghost gids of `dest` (the union over owners; disjoint since each particle has one
    /// owner), sorted ascending.
    [[nodiscard]] std::vector<GlobalId> ghosts(int dest) const;
    /// Number of ghosts of `dest`.
    [[nodiscard]] std::size_t numGhosts(int dest) const;
    /// Total ghost copies over all ranks.
    [[nodiscard]] std::size_t totalGhosts() const { return lists_.size(); }
    /// The underlying lists (links() = every nonempty (owner, dest) message).
    [[nodiscard]] const RankPairLists& lists() const { return lists_; }

  private:
    int ranks_ = 1;
    HaloMethod method_ = HaloMethod::CellRegions;
    RankPairLists lists_;
};

} // namespace stalkdem::decomposition
