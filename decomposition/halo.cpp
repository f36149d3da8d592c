#include "decomposition/halo.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

namespace stalkdem::decomposition
{

namespace
{

/// Relative slack on reach^2 for the CellRegions test (see HaloMethod::CellRegions): the
/// distance to a region and the pair distance round differently, and the superset must not
/// lose a pair the exact version keeps.
constexpr double kRegionSlack = 1e-12;

} // namespace

Halo::Halo(const CellGrid& grid, std::span<const int> cell_part, const Ownership& ownership,
           std::span<const Vec3> positions, std::span<const double> reach, HaloMethod method)
    : ranks_(ownership.ranks()), method_(method)
{
    const std::size_t n = positions.size();
    if (n != ownership.numParticles())
    {
        throw std::invalid_argument("Halo: " + std::to_string(n) + " positions for " +
                                    std::to_string(ownership.numParticles()) + " particles");
    }
    if (!reach.empty() && reach.size() != n)
    {
        throw std::invalid_argument("Halo: " + std::to_string(reach.size()) + " reaches for " +
                                    std::to_string(n) + " particles");
    }
    if (cell_part.size() != static_cast<std::size_t>(grid.numCells()))
    {
        throw std::invalid_argument("Halo: " + std::to_string(cell_part.size()) +
                                    " cell parts for " + std::to_string(grid.numCells()) +
                                    " cells");
    }
    for (const int part : cell_part)
    {
        if (part < 0 || part >= ranks_)
        {
            throw std::invalid_argument("Halo: cell part " + std::to_string(part) +
                                        " outside [0, " + std::to_string(ranks_) + ")");
        }
    }
    const double h = grid.cellSize();
    const auto reachOf = [&](std::size_t p)
    { return reach.empty() ? grid.interactionRange() : reach[p]; };
    for (std::size_t p = 0; p < reach.size(); ++p)
    {
        if (!(reach[p] >= 0.0) || !(reach[p] <= h))
        {
            throw std::invalid_argument("Halo: reach " + std::to_string(reach[p]) + " of gid " +
                                        std::to_string(ownership.gids()[p]) +
                                        " outside [0, cell size " + std::to_string(h) + "]");
        }
    }
    const auto& gids = ownership.gids();
    std::vector<RankPairLists::Entry> entries;

    if (method == HaloMethod::CellRegions)
    {
        for (std::size_t p = 0; p < n; ++p)
        {
            if (cell_part[static_cast<std::size_t>(grid.cellOf(positions[p]))] !=
                ownership.owner(p))
            {
                throw std::invalid_argument("Halo: gid " + std::to_string(gids[p]) +
                                            " is not owned by the part of its cell");
            }
        }
        for (std::size_t p = 0; p < n; ++p)
        {
            const Vec3& x = positions[p];
            const int me = ownership.owner(p);
            const double r = reachOf(p);
            const double r2 = r * r * (1.0 + kRegionSlack);
            const auto c = grid.coordsOf(x);
            /// gap2[d][s]: squared distance along axis d from x to the neighbour layer on side
            /// s - 1. The own layer is at distance 0 (x lies in its region); the regions of
            /// the boundary layers reach to infinity outwards, so a neighbour layer's gap is
            /// measured to its inner face only, which is all a neighbour layer has towards x.
            std::array<std::array<double, 3>, 3> gap2{};
            for (int d = 0; d < 3; ++d)
            {
                const double lower_face = grid.lo()[d] + h * c[d];
                const double upper_face = grid.lo()[d] + h * (c[d] + 1);
                const double below = std::max(0.0, x[d] - lower_face);
                const double above = std::max(0.0, upper_face - x[d]);
                gap2[d][0] = below * below;
                gap2[d][1] = 0.0;
                gap2[d][2] = above * above;
            }
            forEachCellAround(
                grid, c,
                [&](int cell, int dx, int dy, int dz)
                {
                    const int other = cell_part[static_cast<std::size_t>(cell)];
                    if (other == me)
                        return;
                    const double dist2 = gap2[0][static_cast<std::size_t>(dx + 1)] +
                                         gap2[1][static_cast<std::size_t>(dy + 1)] +
                                         gap2[2][static_cast<std::size_t>(dz + 1)];
                    if (dist2 < r2)
                        entries.push_back(RankPairLists::Entry{me, other, gids[p], p});
                });
        }
    }
    else
    {
        /// Bin the particles by cell (counting sort, stable in input order).
        const auto cells = static_cast<std::size_t>(grid.numCells());
        std::vector<int> cell_of(n);
        std::vector<std::size_t> start(cells + 1, 0);
        for (std::size_t p = 0; p < n; ++p)
        {
            cell_of[p] = grid.cellOf(positions[p]);
            ++start[static_cast<std::size_t>(cell_of[p]) + 1];
        }
        std::partial_sum(start.begin(), start.end(), start.begin());
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        std::vector<std::size_t> binned(n);
        for (std::size_t p = 0; p < n; ++p)
        {
            binned[fill[static_cast<std::size_t>(cell_of[p])]++] = p;
        }
        for (std::size_t p = 0; p < n; ++p)
        {
            const Vec3& x = positions[p];
            const int me = ownership.owner(p);
            const double r = reachOf(p);
            const double r2 = r * r;
            forEachCellAround(
                grid, grid.coordsOf(x),
                [&](int cell, int, int, int)
                {
                    const auto b = start[static_cast<std::size_t>(cell)];
                    const auto e = start[static_cast<std::size_t>(cell) + 1];
                    for (std::size_t k = b; k < e; ++k)
                    {
                        const std::size_t q = binned[k];
                        const int other = ownership.owner(q);
                        if (other != me && (positions[q] - x).squaredNorm() < r2)
                            entries.push_back(RankPairLists::Entry{me, other, gids[p], p});
                    }
                });
        }
    }
    lists_ = RankPairLists(std::move(entries));
}

std::vector<GlobalId> Halo::ghosts(int dest) const
{
    std::vector<GlobalId> out;
    for (const auto& link : lists_.links())
    {
        if (link.to == dest)
        {
            const auto g = lists_.gids(link.from, link.to);
            out.insert(out.end(), g.begin(), g.end());
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::size_t Halo::numGhosts(int dest) const
{
    std::size_t count = 0;
    for (const auto& link : lists_.links())
    {
        if (link.to == dest)
        {
            count += link.end - link.begin;
        }
    }
    return count;
}

} // namespace stalkdem::decomposition
