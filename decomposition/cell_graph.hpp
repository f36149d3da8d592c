#pragma once
/// \file
/// The cell graph of the simulation space (issue 4, first building block of the MPI domain
/// decomposition): a regular grid of cubic cells over the bounding box of the simulation, and
/// the graph whose vertices are cells (weighted by the work in each cell) and whose edges join
/// neighbouring cells (weighted by the particles that would become ghosts if the two cells
/// were owned by different ranks). The graph is what partition.hpp hands to METIS.
///
/// No MPI here: the graph is built from global input (all positions), so every rank builds
/// the same graph, or one rank builds it and the caller broadcasts the partition.

#include "core/types.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace stalkdem::decomposition
{

/// A regular grid of cubic cells of edge cellSize() covering the box [lo, hi]. The edge is at
/// least the interaction range (largest contact or bond reach plus the Verlet skin), so that a
/// particle interacts only with particles of its own cell and of its 26 face, edge and corner
/// neighbours. The grid starts at lo and has ceil((hi - lo) / cellSize) cells per axis (at
/// least one), so it may reach slightly past hi; positions outside the grid clamp into the
/// boundary cells (particles that left the box still belong to some cell).
///
/// Cells are numbered x fastest: index = i + nx * (j + ny * k).
class CellGrid
{
  public:
    /// Throws InputError if lo > hi on any axis, if a coordinate is not finite, if
    /// interaction_range <= 0, or if the grid would hold more cells than METIS's 32-bit
    /// indices allow for the 26-neighbour graph (increase min_cell_size then).
    /// \param min_cell_size a coarser cell than the interaction range (fewer, bigger cells:
    ///        a smaller graph and coarser load balance); ignored when below the range.
    CellGrid(const Vec3& lo, const Vec3& hi, double interaction_range, double min_cell_size = 0.0);

    [[nodiscard]] const Vec3& lo() const { return lo_; }
    /// The upper corner of the grid, lo + dims * cellSize (>= the hi given).
    [[nodiscard]] Vec3 hi() const;
    [[nodiscard]] double cellSize() const { return cell_size_; }
    [[nodiscard]] double interactionRange() const { return interaction_range_; }
    [[nodiscard]] const std::array<int, 3>& dims() const { return dims_; }
    [[nodiscard]] int numCells() const { return dims_[0] * dims_[1] * dims_[2]; }

    /// Cell index of integer coordinates (each in [0, dims)).
    [[nodiscard]] int index(int i, int j, int k) const { return i + dims_[0] * (j + dims_[1] * k); }
    /// Integer coordinates of a cell index in [0, numCells()).
    [[nodiscard]] std::array<int, 3> coords(int cell) const;
    /// Integer coordinates of the cell holding a position, clamped into the grid.
    [[nodiscard]] std::array<int, 3> coordsOf(const Vec3& position) const;
    /// Index of the cell holding a position, clamped into the grid.
    [[nodiscard]] int cellOf(const Vec3& position) const;
    /// Lower corner of a cell.
    [[nodiscard]] Vec3 cellLo(int cell) const;

  private:
    Vec3 lo_;
    double interaction_range_;
    double cell_size_;
    std::array<int, 3> dims_{};
};

/// The cell graph in compressed sparse row form, as METIS takes it: the neighbours of cell c
/// are adjncy[xadj[c] .. xadj[c+1]), sorted by cell index, with the weight of each edge in
/// edgeWeights() at the same position. The graph is symmetric (c lists d iff d lists c, with
/// the same weight) and has no self-loops.
///
/// Why the 26-neighbourhood and not face neighbours only: the METIS edge cut should
/// approximate the ghost communication, and a rank needs ghosts from every cell within the
/// interaction range of its own, which includes edge and corner neighbours (cell size >=
/// range). With face neighbours only, a diagonal (staircase) boundary would look free to
/// METIS although its particles still exchange ghosts across edges and corners. The edge
/// weights already rank face > edge > corner neighbours by geometry: they count the particles
/// within the interaction range of the neighbour cell, and for a uniform density that number
/// scales with the shared area (face), length (edge) or point (corner).
class CellGraph
{
  public:
    /// The 26-neighbour topology of the grid, every vertex weight 0 and every edge weight 1.
    explicit CellGraph(const CellGrid& grid);

    [[nodiscard]] const CellGrid& grid() const { return grid_; }
    [[nodiscard]] int numVertices() const { return grid_.numCells(); }
    /// Number of directed edges (each undirected edge appears twice), = adjncy().size().
    [[nodiscard]] std::int64_t numDirectedEdges() const
    {
        return static_cast<std::int64_t>(adjncy_.size());
    }
    [[nodiscard]] const std::vector<std::int64_t>& xadj() const { return xadj_; }
    [[nodiscard]] const std::vector<int>& adjncy() const { return adjncy_; }
    [[nodiscard]] const std::vector<std::int64_t>& vertexWeights() const { return vertex_weights_; }
    [[nodiscard]] const std::vector<std::int64_t>& edgeWeights() const { return edge_weights_; }

    /// Position of the edge (cell, neighbour) in adjncy()/edgeWeights(), or -1 if the two
    /// cells are not neighbours.
    [[nodiscard]] std::int64_t edgeIndex(int cell, int neighbour) const;

    /// Sets the work per cell directly (size numVertices(), each >= 0). Throws
    /// std::invalid_argument otherwise.
    void setVertexWeights(std::vector<std::int64_t> weights);

    /// Vertex weight = the sum over the particles in each cell of their work (for example
    /// 1 + contacts + bonds of each particle, counted once per particle). An empty work span
    /// counts 1 per particle; otherwise work.size() must equal positions.size() (else
    /// std::invalid_argument) and each entry must be >= 0.
    void setWorkFromParticles(std::span<const Vec3> positions,
                              std::span<const std::int64_t> work = {});

    /// Edge weight of (c, d) = the number of particles of c within the interaction range of
    /// cell d, plus those of d within range of c, plus 1 so that empty neighbours still
    /// connect. The first two terms are the ghosts the pair would exchange if c and d were
    /// owned by different ranks. Distance to a cell is the distance to its box; a particle
    /// outside the grid is assigned (clamped) to a boundary cell but measured at its true
    /// position.
    void setEdgeWeightsFromParticles(std::span<const Vec3> positions);

  private:
    CellGrid grid_;
    std::vector<std::int64_t> xadj_;
    std::vector<int> adjncy_;
    std::vector<std::int64_t> vertex_weights_;
    std::vector<std::int64_t> edge_weights_;
};

/// The graph with both weights from one set of particles: setWorkFromParticles(positions,
/// work) and setEdgeWeightsFromParticles(positions).
[[nodiscard]] CellGraph makeCellGraph(const CellGrid& grid, std::span<const Vec3> positions,
                                      std::span<const std::int64_t> work = {});

/// Calls f(cell, dx, dy, dz) for the cell at coordinates c and its up to 26 neighbours inside
/// the grid, dz outermost and dx innermost: with x-fastest numbering the cells come out in
/// ascending index order.
template <class F> void forEachCellAround(const CellGrid& grid, const std::array<int, 3>& c, F&& f)
{
    const auto& dims = grid.dims();
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
            {
                const int i = c[0] + dx, j = c[1] + dy, k = c[2] + dz;
                if (i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2])
                    f(grid.index(i, j, k), dx, dy, dz);
            }
}

} // namespace stalkdem::decomposition
