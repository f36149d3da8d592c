#include "decomposition/cell_graph.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace stalkdem::decomposition
{

namespace
{

/// METIS (Debian 12 build) uses 32-bit idx_t for vertex ids and CSR offsets; the 26-neighbour
/// graph has at most 26 directed edges per cell, so its offsets stay below 2^31 when the cell
/// count does below 2^31 / 27.
constexpr std::int64_t kMaxCells = std::numeric_limits<std::int32_t>::max() / 27;

} // namespace

CellGrid::CellGrid(const Vec3& lo, const Vec3& hi, double interaction_range, double min_cell_size)
    : lo_(lo), interaction_range_(interaction_range)
{
    if (!lo.allFinite() || !hi.allFinite())
    {
        throw InputError("cell grid: the bounding box corners must be finite");
    }
    if (!(interaction_range > 0.0) || !std::isfinite(interaction_range))
    {
        throw InputError("cell grid: the interaction range must be positive and finite, got " +
                         std::to_string(interaction_range));
    }
    cell_size_ = std::max(interaction_range, std::isfinite(min_cell_size) ? min_cell_size : 0.0);
    std::int64_t total = 1;
    for (int d = 0; d < 3; ++d)
    {
        const double extent = hi[d] - lo[d];
        if (extent < 0.0)
        {
            throw InputError("cell grid: the bounding box has hi < lo on axis " +
                             std::to_string(d));
        }
        /// The relative slack keeps an extent that is an exact multiple of the cell size from
        /// gaining an extra, empty layer of cells through rounding.
        const double n = std::ceil(extent / cell_size_ * (1.0 - 1e-12));
        if (n > static_cast<double>(kMaxCells))
        {
            throw InputError("cell grid: too many cells; increase the cell size");
        }
        dims_[d] = std::max(1, static_cast<int>(n));
        total *= dims_[d];
        if (total > kMaxCells)
        {
            throw InputError("cell grid: " + std::to_string(total) +
                             "+ cells exceed METIS's 32-bit index limit; increase the cell size");
        }
    }
}

Vec3 CellGrid::hi() const
{
    return lo_ + cell_size_ * Vec3(dims_[0], dims_[1], dims_[2]);
}

std::array<int, 3> CellGrid::coords(int cell) const
{
    const int i = cell % dims_[0];
    const int j = (cell / dims_[0]) % dims_[1];
    const int k = cell / (dims_[0] * dims_[1]);
    return {i, j, k};
}

std::array<int, 3> CellGrid::coordsOf(const Vec3& position) const
{
    std::array<int, 3> c{};
    for (int d = 0; d < 3; ++d)
    {
        /// Clamp in floating point first: a far-away (or NaN) position must not overflow the
        /// integer conversion. NaN compares false and lands in cell 0.
        const double x = (position[d] - lo_[d]) / cell_size_;
        const double clamped = x > 0.0 ? std::min(x, static_cast<double>(dims_[d] - 1)) : 0.0;
        c[d] = static_cast<int>(clamped);
    }
    return c;
}

int CellGrid::cellOf(const Vec3& position) const
{
    const auto c = coordsOf(position);
    return index(c[0], c[1], c[2]);
}

Vec3 CellGrid::cellLo(int cell) const
{
    const auto c = coords(cell);
    return lo_ + cell_size_ * Vec3(c[0], c[1], c[2]);
}

namespace
{

/// Calls f(dx, dy, dz, neighbour) for the up to 26 neighbours of the cell at coordinates c, in
/// ascending index order, which CellGraph::edgeIndex() relies on.
template <class F> void forEachNeighbour(const CellGrid& grid, const std::array<int, 3>& c, F&& f)
{
    forEachCellAround(grid, c,
                      [&](int cell, int dx, int dy, int dz)
                      {
                          if (dx != 0 || dy != 0 || dz != 0)
                              f(dx, dy, dz, cell);
                      });
}

} // namespace

CellGraph::CellGraph(const CellGrid& grid) : grid_(grid)
{
    const int n = grid_.numCells();
    xadj_.reserve(static_cast<std::size_t>(n) + 1);
    adjncy_.reserve(static_cast<std::size_t>(n) * 26);
    xadj_.push_back(0);
    for (int cell = 0; cell < n; ++cell)
    {
        const auto c = grid_.coords(cell);
        forEachNeighbour(grid_, c,
                         [&](int, int, int, int neighbour) { adjncy_.push_back(neighbour); });
        xadj_.push_back(static_cast<std::int64_t>(adjncy_.size()));
    }
    vertex_weights_.assign(static_cast<std::size_t>(n), 0);
    edge_weights_.assign(adjncy_.size(), 1);
}

std::int64_t CellGraph::edgeIndex(int cell, int neighbour) const
{
    if (cell < 0 || cell >= numVertices())
    {
        return -1;
    }
    const auto begin = adjncy_.begin() + xadj_[static_cast<std::size_t>(cell)];
    const auto end = adjncy_.begin() + xadj_[static_cast<std::size_t>(cell) + 1];
    const auto it = std::lower_bound(begin, end, neighbour);
    if (it == end || *it != neighbour)
    {
        return -1;
    }
    return it - adjncy_.begin();
}

void CellGraph::setVertexWeights(std::vector<std::int64_t> weights)
{
    if (weights.size() != static_cast<std::size_t>(numVertices()))
    {
        throw std::invalid_argument(
            "CellGraph::setVertexWeights: " + std::to_string(weights.size()) + " weights for " +
            std::to_string(numVertices()) + " cells");
    }
    if (std::any_of(weights.begin(), weights.end(), [](std::int64_t w) { return w < 0; }))
    {
        throw std::invalid_argument("CellGraph::setVertexWeights: negative weight");
    }
    vertex_weights_ = std::move(weights);
}

void CellGraph::setWorkFromParticles(std::span<const Vec3> positions,
                                     std::span<const std::int64_t> work)
{
    if (!work.empty() && work.size() != positions.size())
    {
        throw std::invalid_argument(
            "CellGraph::setWorkFromParticles: " + std::to_string(work.size()) +
            " work counts for " + std::to_string(positions.size()) + " particles");
    }
    std::vector<std::int64_t> weights(static_cast<std::size_t>(numVertices()), 0);
    for (std::size_t p = 0; p < positions.size(); ++p)
    {
        const std::int64_t w = work.empty() ? 1 : work[p];
        if (w < 0)
        {
            throw std::invalid_argument("CellGraph::setWorkFromParticles: negative work");
        }
        weights[static_cast<std::size_t>(grid_.cellOf(positions[p]))] += w;
    }
    vertex_weights_ = std::move(weights);
}

void CellGraph::setEdgeWeightsFromParticles(std::span<const Vec3> positions)
{
    /// near[e] counts the particles of cell c within range of neighbour adjncy[e] (directed);
    /// the undirected weight adds both directions.
    std::vector<std::int64_t> near(adjncy_.size(), 0);
    const double range = grid_.interactionRange();
    const double range2 = range * range;
    const double h = grid_.cellSize();
    const auto& dims = grid_.dims();
    for (const Vec3& x : positions)
    {
        const auto c = grid_.coordsOf(x);
        const int cell = grid_.index(c[0], c[1], c[2]);
        const Vec3 lo = grid_.lo() + h * Vec3(c[0], c[1], c[2]);
        /// Squared distance component to the neighbour on side s (-1, 0, +1) of each axis;
        /// 0 for s = 0 (same layer). Negative gaps (a clamped particle outside the grid) are
        /// distance 0.
        std::array<std::array<double, 3>, 3> gap2{};
        bool any_near = false;
        for (int d = 0; d < 3; ++d)
        {
            const double below = std::max(0.0, x[d] - lo[d]);
            const double above = std::max(0.0, lo[d] + h - x[d]);
            gap2[d][0] = below * below;
            gap2[d][1] = 0.0;
            gap2[d][2] = above * above;
            any_near = any_near || (c[d] > 0 && gap2[d][0] < range2) ||
                       (c[d] + 1 < dims[d] && gap2[d][2] < range2);
        }
        if (!any_near)
        {
            continue;
        }
        forEachNeighbour(grid_, c,
                         [&](int dx, int dy, int dz, int neighbour)
                         {
                             const double dist2 = gap2[0][static_cast<std::size_t>(dx + 1)] +
                                                  gap2[1][static_cast<std::size_t>(dy + 1)] +
                                                  gap2[2][static_cast<std::size_t>(dz + 1)];
                             if (dist2 < range2)
                                 ++near[static_cast<std::size_t>(edgeIndex(cell, neighbour))];
                         });
    }
    for (int cell = 0; cell < numVertices(); ++cell)
    {
        for (std::int64_t e = xadj_[static_cast<std::size_t>(cell)];
             e < xadj_[static_cast<std::size_t>(cell) + 1]; ++e)
        {
            const int other = adjncy_[static_cast<std::size_t>(e)];
            const std::int64_t back = edgeIndex(other, cell);
            edge_weights_[static_cast<std::size_t>(e)] =
                near[static_cast<std::size_t>(e)] + near[static_cast<std::size_t>(back)] + 1;
        }
    }
}

CellGraph makeCellGraph(const CellGrid& grid, std::span<const Vec3> positions,
                        std::span<const std::int64_t> work)
{
    CellGraph graph(grid);
    graph.setWorkFromParticles(positions, work);
    graph.setEdgeWeightsFromParticles(positions);
    return graph;
}

} // namespace stalkdem::decomposition
