#pragma once
/// \file
/// The communication layer: the MPI implementation of ParallelContext. It owns the cell grid
/// and its partition, moves particles with their bonds and springs to the ranks that own
/// their cells (migration), builds the ghost lists (Halo, CellRegions) and forwards the ghosts'
/// kinematics every step, sums exact loads over the ranks, and repartitions with METIS when
/// the measured work is imbalanced. The pure parts (cell graph, partition, ownership, halo)
/// are in the other files of decomposition/; this one calls MPI and the simulation's state,
/// and the simulation calls it only through the ParallelContext interface.

#include "decomposition/cell_graph.hpp"
#include "decomposition/exact_reduce.hpp"
#include "sim/parallel_context.hpp"

#include <mpi.h>

#include <memory>
#include <optional>
#include <vector>

namespace stalkdem::decomposition
{

struct MpiDomainOptions
{
    /// Repartition when max / mean work over the ranks exceeds this (deck:
    /// parallel.rebalance_threshold), in measured compute time per step. 1 repartitions at
    /// every check.
    double rebalance_threshold = 1.1;
    /// Fewest steps between two repartitions (deck: parallel.rebalance_interval).
    std::int64_t rebalance_interval = 200;
    /// Repartition only once the imbalance has cost, since the last repartition, this many
    /// times what that repartition took (deck: parallel.rebalance_payback). The cost is the
    /// slowest rank's compute time per step over the mean, summed over the steps: the rule
    /// of Menon et al. (IEEE Cluster 2012, "Automated load balancing invocation"), which keeps a
    /// cheap, noisy phase (particles held by a feed) from repartitioning every interval. 0: on the
    /// threshold alone.
    double rebalance_payback = 1.0;
    /// Cells are at least the interaction range, and at least this (m), and so coarse that
    /// the grid has at most kMaxCells cells.
    double min_cell_size = 0;
    static constexpr int kMaxCells = 1 << 18;
};

class MpiDomain final : public ParallelContext
{
  public:
    /// comm must outlive the domain.
    MpiDomain(MPI_Comm comm, MpiDomainOptions options = {});

    int rank() const override { return _rank; }
    int ranks() const override { return _size; }
    bool any(bool local) override;
    void sum(std::span<ExactSum> values) override;
    Distribution distribute(SimulationState mine, std::span<const std::int64_t> work,
                            const DomainSpec& domain, std::int64_t step) override;
    void updateGhosts(ParticleStore& p) override;
    bool rebalanceDue(double seconds_per_step, std::int64_t step) override;
    std::vector<RebalanceEvent> takeRebalanceEvents() override;

    /// The grid and the part (rank) of every cell; empty before the first distribute().
    const std::optional<CellGrid>& grid() const { return _grid; }
    const std::vector<int>& cellParts() const { return _part; }
    /// Bytes this rank sent in updateGhosts() and distribute() so far, and the seconds spent
    /// in them (for the benchmark's communication share).
    std::uint64_t bytesSent() const { return _bytes_sent; }
    double commSeconds() const { return _comm_seconds; }

  private:
    /// New cell parts from the work of the particles of all ranks (METIS on rank 0,
    /// relabelled to keep as many cells as possible on their old rank, broadcast).
    void repartition(const SimulationState& mine, std::span<const std::int64_t> work);
    double imbalance(std::span<const std::int64_t> work);

    MPI_Comm _comm;
    int _rank = 0, _size = 1;
    ExactReducer _exact;
    MpiDomainOptions _opt;
    std::optional<CellGrid> _grid;
    std::vector<int> _part;
    std::int64_t _last_repartition = 0;
    bool _rebalance_requested = false;
    // The payback rule's account, the same on every rank (built from reduced values): the
    // compute time lost to imbalance since the last repartition, the step it was last
    // measured at, and the wall time the last repartition took (slowest rank).
    double _lost_seconds = 0;
    std::int64_t _last_check = 0;
    double _repartition_seconds = 0;
    bool paidBack() const { return _lost_seconds >= _opt.rebalance_payback * _repartition_seconds; }
    double _predicted_imbalance = 1; ///< of the last partition, from the cell work
    std::vector<RebalanceEvent> _events;
    // ghost exchange lists: owned rows sent to each destination, ghosts received per source
    std::vector<int> _send_ranks, _recv_ranks;
    std::vector<std::vector<std::size_t>> _send_rows;
    std::vector<std::size_t> _recv_count, _recv_first;
    /// Ghost slot (index after the owned particles) of the k-th ghost received: the ghosts
    /// are handed over sorted by gid, whatever rank sent them.
    std::vector<std::size_t> _recv_slot;
    std::vector<std::vector<double>> _send_buf, _recv_buf;
    std::uint64_t _bytes_sent = 0;
    double _comm_seconds = 0;
};

} // namespace stalkdem::decomposition
