#pragma once
/// \file
/// What the time loop needs from the ranks it runs on, as an interface so that the simulation
/// knows nothing of MPI: the communication layer (decomposition/mpi_domain.hpp) implements it
/// and calls into the simulation's state, never the reverse.
///
/// Every call is collective: all ranks make it, in the same order.

#include "core/exact_sum.hpp"
#include "sim/state.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace stalkdem
{

/// The space the decomposition cuts into cells, and the reach of the interactions.
struct DomainSpec
{
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero(); ///< m, box of the cells; particles outside clamp in
    /// m, a particle interacts only with particles closer than this at a neighbour rebuild:
    /// the largest contact, bond-formation or bond reach plus the Verlet skin.
    double interaction_range = 0;
};

/// What a repartition did, for the progress log.
struct RebalanceEvent
{
    std::int64_t step = 0;
    /// max / mean work over the ranks, measured before; and after, as the new partition
    /// predicts it from the work per cell
    double imbalance_before = 0, imbalance_after = 0;
    std::size_t moved = 0; ///< particles that changed owner
    double seconds = 0;    ///< wall time of partition + migration
};

/// The particles of one rank after a redistribution.
struct Distribution
{
    /// The owned particles sorted by gid, with every bond and contact spring that touches one
    /// of them (bonds and springs between an owned particle and a ghost are held by both
    /// ranks) and their wall and body springs.
    SimulationState owned;
    /// Copies of the particles of other ranks within the interaction range of an owned
    /// particle, in the order updateGhosts() fills them.
    ParticleStore ghosts;
};

class ParallelContext
{
  public:
    virtual ~ParallelContext() = default;
    virtual int rank() const = 0;
    virtual int ranks() const = 0;

    /// True on every rank when any rank passes true.
    virtual bool any(bool local) = 0;
    /// Element-wise exact sums over the ranks, in place.
    virtual void sum(std::span<ExactSum> values) = 0;

    /// Hands every particle to the rank that owns its cell and builds the ghost lists.
    /// `mine` holds what this rank owns now (any rank may pass everything, the others
    /// nothing), `work` the cost of each of its particles: at the first call a count (1 +
    /// contacts + bonds, say), later the measured compute time of this rank shared out over
    /// its particles in proportion to that count (ns), so that the sum over a rank is its
    /// measured time. The first call fixes the cells from `domain` and partitions them;
    /// later calls repartition when rebalanceDue() said so, or when the imbalance of `work`
    /// passes the configured threshold. Throws std::runtime_error when a bond or spring names
    /// a particle that no rank owns.
    virtual Distribution distribute(SimulationState mine, std::span<const std::int64_t> work,
                                    const DomainSpec& domain, std::int64_t step) = 0;

    /// Whether to repartition now: true on every rank when the configured interval has
    /// passed since the last partition and the most compute time per step on a rank over the
    /// mean (`seconds_per_step` is this rank's) exceeds the threshold. The partition never
    /// changes the results, so measured times may decide it.
    virtual bool rebalanceDue(double seconds_per_step, std::int64_t step) = 0;

    /// Copies position, velocity and angular velocity of the owned particles p[0, n_owned)
    /// into the ghosts p[n_owned, size()) of the other ranks.
    virtual void updateGhosts(ParticleStore& p) = 0;

    /// Repartitions done since the last call.
    virtual std::vector<RebalanceEvent> takeRebalanceEvents() = 0;
};

} // namespace stalkdem
