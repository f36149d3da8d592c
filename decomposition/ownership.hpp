#pragma once
/// \file
/// Who owns each particle (issue 4, second building block of the MPI decomposition): the owner
/// rank of every particle from the partition of the cell grid, the particles of each rank
/// sorted by global id, and the migration plan between two ownerships ("rank a sends these
/// gids to rank b").
///
/// No MPI here, in the style of Cabana's Distributor: the classes are pure functions of
/// global input (all positions, all gids) that list what has to move; the caller packs and
/// communicates. So every list can be tested serially against brute force, and every rank
/// that builds them from the same input gets the same lists.

#include "core/types.hpp"
#include "decomposition/cell_graph.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace stalkdem::decomposition
{

/// Lists of particles keyed by an ordered rank pair (from, to), each sorted by global id,
/// stored sparsely (only pairs with a nonzero list), so that the memory does not grow with
/// ranks^2. Each entry carries the gid and the particle's index in the input arrays of
/// whoever built the lists (for packing).
class RankPairLists
{
  public:
    /// One (from, to) pair with a nonempty list: its entries are [begin, end) of gids()/indices().
    struct Link
    {
        int from = 0;
        int to = 0;
        std::size_t begin = 0;
        std::size_t end = 0;
        bool operator==(const Link&) const = default;
    };
    struct Entry
    {
        int from = 0;
        int to = 0;
        GlobalId gid = 0;
        std::size_t index = 0;
    };

    RankPairLists() = default;
    /// Sorts the entries by (from, to, gid) and drops exact duplicates (same from, to, gid).
    explicit RankPairLists(std::vector<Entry> entries);

    /// The gids that `from` sends to `to`, sorted ascending; empty if none.
    [[nodiscard]] std::span<const GlobalId> gids(int from, int to) const;
    /// The input indices of gids(from, to), in the same order.
    [[nodiscard]] std::span<const std::size_t> indices(int from, int to) const;
    /// All nonempty pairs, sorted by (from, to).
    [[nodiscard]] const std::vector<Link>& links() const { return links_; }
    /// Total number of entries over all pairs.
    [[nodiscard]] std::size_t size() const { return gids_.size(); }
    /// The ranks that `from` sends to (sorted), and the ranks that send to `to` (sorted).
    [[nodiscard]] std::vector<int> destinations(int from) const;
    [[nodiscard]] std::vector<int> sources(int to) const;

    bool operator==(const RankPairLists&) const = default;

  private:
    [[nodiscard]] const Link* find(int from, int to) const;

    std::vector<Link> links_;
    std::vector<GlobalId> gids_;
    std::vector<std::size_t> indices_;
};

/// The owner rank of every particle and the owned particles of every rank.
///
/// Particles are given as parallel arrays (positions and gids, index p = one particle, in any
/// order). The owned list of each rank is sorted by gid, whatever the input order, so that
/// downstream loops (force sums, output) run in a canonical order that does not depend on the
/// rank count or on the history of migrations.
class Ownership
{
  public:
    /// Owner of particle p = cell_part[grid.cellOf(positions[p])] (cellOf clamps positions
    /// outside the grid into the boundary cells, so every particle has an owner).
    /// Throws std::invalid_argument if ranks < 1, cell_part.size() != grid.numCells(), a part
    /// is outside [0, ranks), positions.size() != gids.size(), or a gid appears twice.
    Ownership(const CellGrid& grid, std::span<const int> cell_part, int ranks,
              std::span<const Vec3> positions, std::span<const GlobalId> gids);

    /// Ownership from given owner ranks (owners[p] in [0, ranks)), same checks.
    Ownership(int ranks, std::vector<int> owners, std::span<const GlobalId> gids);

    [[nodiscard]] int ranks() const { return ranks_; }
    [[nodiscard]] std::size_t numParticles() const { return owner_.size(); }
    /// The gids in input order.
    [[nodiscard]] const std::vector<GlobalId>& gids() const { return gids_; }
    /// Owner rank per input index.
    [[nodiscard]] const std::vector<int>& owners() const { return owner_; }
    [[nodiscard]] int owner(std::size_t particle) const { return owner_[particle]; }
    /// Owner of a gid, or -1 if the gid is not one of the particles (binary search).
    [[nodiscard]] int ownerOfGid(GlobalId gid) const;

    /// The gids owned by a rank, sorted ascending.
    [[nodiscard]] std::span<const GlobalId> ownedGids(int rank) const;
    /// The input indices of ownedGids(rank), in the same order.
    [[nodiscard]] std::span<const std::size_t> ownedIndices(int rank) const;
    /// Number of particles a rank owns.
    [[nodiscard]] std::size_t numOwned(int rank) const { return ownedGids(rank).size(); }

    /// All input indices sorted by gid (the canonical global order).
    [[nodiscard]] const std::vector<std::size_t>& indicesByGid() const { return by_gid_; }

  private:
    void build();

    int ranks_ = 1;
    std::vector<GlobalId> gids_;
    std::vector<int> owner_;
    std::vector<std::size_t> by_gid_;
    /// CSR over ranks: rank r owns owned_gids_[offsets_[r] .. offsets_[r+1]).
    std::vector<std::size_t> offsets_;
    std::vector<GlobalId> owned_gids_;
    std::vector<std::size_t> owned_indices_;
};

/// Which particles change owner between two ownerships of the same particles (matched by gid,
/// so the two may list them in different input orders, as after a migration):
/// exports(a, b) lists, sorted by gid, the particles that rank a owned before and rank b owns
/// after (a != b). Applying it (each rank drops what it exports and adds what it imports)
/// turns the old owned lists into the new ones. Bonds and contact histories are not listed
/// here: they follow their particles, and the caller decides how (issue 4).
class MigrationPlan
{
  public:
    /// Throws std::invalid_argument if the rank counts differ or the gid sets differ (the
    /// message names the first gid found in only one of them: never a silent loss).
    MigrationPlan(const Ownership& before, const Ownership& after);

    [[nodiscard]] int ranks() const { return ranks_; }
    /// Gids rank `from` sends to rank `to`, sorted.
    [[nodiscard]] std::span<const GlobalId> exports(int from, int to) const
    {
        return lists_.gids(from, to);
    }
    /// Input indices in `before` of exports(from, to) (for packing on the sending side).
    [[nodiscard]] std::span<const std::size_t> exportIndices(int from, int to) const
    {
        return lists_.indices(from, to);
    }
    /// The underlying lists (links() = every nonempty (from, to) message).
    [[nodiscard]] const RankPairLists& lists() const { return lists_; }
    /// Number of particles that change owner.
    [[nodiscard]] std::size_t numMoved() const { return lists_.size(); }

  private:
    int ranks_ = 1;
    RankPairLists lists_;
};

} // namespace stalkdem::decomposition
