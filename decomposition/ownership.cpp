#include "decomposition/ownership.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

namespace stalkdem::decomposition
{

RankPairLists::RankPairLists(std::vector<Entry> entries)
{
    const auto key = [](const Entry& e) { return std::tie(e.from, e.to, e.gid); };
    std::sort(entries.begin(), entries.end(),
              [&](const Entry& a, const Entry& b) { return key(a) < key(b); });
    entries.erase(std::unique(entries.begin(), entries.end(),
                              [&](const Entry& a, const Entry& b) { return key(a) == key(b); }),
                  entries.end());
    gids_.reserve(entries.size());
    indices_.reserve(entries.size());
    for (const Entry& e : entries)
    {
        if (links_.empty() || links_.back().from != e.from || links_.back().to != e.to)
        {
            links_.push_back(Link{e.from, e.to, gids_.size(), gids_.size()});
        }
        gids_.push_back(e.gid);
        indices_.push_back(e.index);
        links_.back().end = gids_.size();
    }
}

const RankPairLists::Link* RankPairLists::find(int from, int to) const
{
    const auto it = std::lower_bound(links_.begin(), links_.end(), std::make_pair(from, to),
                                     [](const Link& l, const std::pair<int, int>& k)
                                     { return std::make_pair(l.from, l.to) < k; });
    if (it == links_.end() || it->from != from || it->to != to)
    {
        return nullptr;
    }
    return &*it;
}

std::span<const GlobalId> RankPairLists::gids(int from, int to) const
{
    const Link* l = find(from, to);
    if (l == nullptr)
    {
        return {};
    }
    return std::span<const GlobalId>(gids_).subspan(l->begin, l->end - l->begin);
}

std::span<const std::size_t> RankPairLists::indices(int from, int to) const
{
    const Link* l = find(from, to);
    if (l == nullptr)
    {
        return {};
    }
    return std::span<const std::size_t>(indices_).subspan(l->begin, l->end - l->begin);
}

std::vector<int> RankPairLists::destinations(int from) const
{
    std::vector<int> out;
    for (const Link& l : links_)
    {
        if (l.from == from)
        {
            out.push_back(l.to);
        }
    }
    return out; // links_ is sorted by (from, to): already sorted
}

std::vector<int> RankPairLists::sources(int to) const
{
    std::vector<int> out;
    for (const Link& l : links_)
    {
        if (l.to == to)
        {
            out.push_back(l.from);
        }
    }
    return out; // sorted by from, since links_ is sorted by (from, to)
}

namespace
{

std::vector<int> ownersFromCells(const CellGrid& grid, std::span<const int> cell_part,
                                 std::span<const Vec3> positions)
{
    if (cell_part.size() != static_cast<std::size_t>(grid.numCells()))
    {
        throw std::invalid_argument("Ownership: " + std::to_string(cell_part.size()) +
                                    " cell parts for " + std::to_string(grid.numCells()) +
                                    " cells");
    }
    std::vector<int> owners(positions.size());
    for (std::size_t p = 0; p < positions.size(); ++p)
    {
        owners[p] = cell_part[static_cast<std::size_t>(grid.cellOf(positions[p]))];
    }
    return owners;
}

} // namespace

Ownership::Ownership(const CellGrid& grid, std::span<const int> cell_part, int ranks,
                     std::span<const Vec3> positions, std::span<const GlobalId> gids)
    : Ownership(ranks, ownersFromCells(grid, cell_part, positions), gids)
{
}

Ownership::Ownership(int ranks, std::vector<int> owners, std::span<const GlobalId> gids)
    : ranks_(ranks), gids_(gids.begin(), gids.end()), owner_(std::move(owners))
{
    if (ranks < 1)
    {
        throw std::invalid_argument("Ownership: rank count must be >= 1, got " +
                                    std::to_string(ranks));
    }
    if (owner_.size() != gids_.size())
    {
        throw std::invalid_argument("Ownership: " + std::to_string(owner_.size()) +
                                    " particles but " + std::to_string(gids_.size()) + " gids");
    }
    for (std::size_t p = 0; p < owner_.size(); ++p)
    {
        if (owner_[p] < 0 || owner_[p] >= ranks_)
        {
            throw std::invalid_argument("Ownership: owner " + std::to_string(owner_[p]) +
                                        " of gid " + std::to_string(gids_[p]) + " outside [0, " +
                                        std::to_string(ranks_) + ")");
        }
    }
    build();
}

void Ownership::build()
{
    const std::size_t n = gids_.size();
    by_gid_.resize(n);
    std::iota(by_gid_.begin(), by_gid_.end(), std::size_t{0});
    std::sort(by_gid_.begin(), by_gid_.end(),
              [&](std::size_t a, std::size_t b) { return gids_[a] < gids_[b]; });
    for (std::size_t k = 1; k < n; ++k)
    {
        if (gids_[by_gid_[k]] == gids_[by_gid_[k - 1]])
        {
            throw std::invalid_argument("Ownership: gid " + std::to_string(gids_[by_gid_[k]]) +
                                        " appears twice");
        }
    }
    /// Counting sort by owner over the gid-sorted order: stable, so each rank's list stays
    /// sorted by gid.
    offsets_.assign(static_cast<std::size_t>(ranks_) + 1, 0);
    for (const int r : owner_)
    {
        ++offsets_[static_cast<std::size_t>(r) + 1];
    }
    std::partial_sum(offsets_.begin(), offsets_.end(), offsets_.begin());
    std::vector<std::size_t> fill(offsets_.begin(), offsets_.end() - 1);
    owned_gids_.resize(n);
    owned_indices_.resize(n);
    for (const std::size_t p : by_gid_)
    {
        const std::size_t slot = fill[static_cast<std::size_t>(owner_[p])]++;
        owned_gids_[slot] = gids_[p];
        owned_indices_[slot] = p;
    }
}

int Ownership::ownerOfGid(GlobalId gid) const
{
    const auto it = std::lower_bound(by_gid_.begin(), by_gid_.end(), gid,
                                     [&](std::size_t p, GlobalId g) { return gids_[p] < g; });
    if (it == by_gid_.end() || gids_[*it] != gid)
    {
        return -1;
    }
    return owner_[*it];
}

std::span<const GlobalId> Ownership::ownedGids(int rank) const
{
    if (rank < 0 || rank >= ranks_)
    {
        return {};
    }
    const std::size_t b = offsets_[static_cast<std::size_t>(rank)];
    const std::size_t e = offsets_[static_cast<std::size_t>(rank) + 1];
    return std::span<const GlobalId>(owned_gids_).subspan(b, e - b);
}

std::span<const std::size_t> Ownership::ownedIndices(int rank) const
{
    if (rank < 0 || rank >= ranks_)
    {
        return {};
    }
    const std::size_t b = offsets_[static_cast<std::size_t>(rank)];
    const std::size_t e = offsets_[static_cast<std::size_t>(rank) + 1];
    return std::span<const std::size_t>(owned_indices_).subspan(b, e - b);
}

MigrationPlan::MigrationPlan(const Ownership& before, const Ownership& after)
    : ranks_(before.ranks())
{
    if (before.ranks() != after.ranks())
    {
        throw std::invalid_argument("MigrationPlan: rank counts differ (" +
                                    std::to_string(before.ranks()) + " before, " +
                                    std::to_string(after.ranks()) + " after)");
    }
    const auto& ob = before.indicesByGid();
    const auto& oa = after.indicesByGid();
    const auto& gb = before.gids();
    const auto& ga = after.gids();
    /// Walk both gid-sorted orders together; the first mismatch is a gid present on one side
    /// only (the smaller of the two).
    const std::size_t n = std::min(ob.size(), oa.size());
    for (std::size_t k = 0; k < n; ++k)
    {
        if (gb[ob[k]] != ga[oa[k]])
        {
            const bool lost = gb[ob[k]] < ga[oa[k]];
            throw std::invalid_argument(
                "MigrationPlan: gid " + std::to_string(lost ? gb[ob[k]] : ga[oa[k]]) +
                (lost ? " is in the old ownership only" : " is in the new ownership only"));
        }
    }
    if (ob.size() != oa.size())
    {
        const bool lost = ob.size() > oa.size();
        throw std::invalid_argument(
            "MigrationPlan: gid " + std::to_string(lost ? gb[ob[n]] : ga[oa[n]]) +
            (lost ? " is in the old ownership only" : " is in the new ownership only"));
    }
    std::vector<RankPairLists::Entry> moved;
    for (std::size_t k = 0; k < n; ++k)
    {
        const int from = before.owner(ob[k]);
        const int to = after.owner(oa[k]);
        if (from != to)
        {
            moved.push_back(RankPairLists::Entry{from, to, gb[ob[k]], ob[k]});
        }
    }
    lists_ = RankPairLists(std::move(moved));
}

} // namespace stalkdem::decomposition
