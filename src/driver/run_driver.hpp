#pragma once
/// \file
/// Runs a validated deck: time-step check, the time loop, progress lines, and all outputs
/// (summary.json, timeseries.csv, broken_bonds.csv, probe_*.csv, HDF5/XDMF snapshots) and
/// checkpoints (checkpoint.h5, written atomically).

#include "deck/deck.hpp"
#include "sim/simulation.hpp"

#include <mpi.h>

#include <filesystem>
#include <functional>
#include <string>

namespace stalkdem
{

/// Throws InputError (naming simulation.dt) when dt exceeds the allowed fraction of the
/// critical step and the deck/CLI did not allow it. Collective over `comm` (the critical step
/// is the smallest over the ranks).
void checkTimeStep(const Simulation& sim, const deck::Deck& d, MPI_Comm comm = MPI_COMM_SELF);

/// Human-readable report for `stalkdem check`.
std::string checkReport(const Simulation& sim, const deck::Deck& d);

/// Collective: the whole state of a run on rank 0, merged from every rank's share in
/// canonical (gid) order (codec::merge); other ranks get an empty state.
SimulationState gatherState(const Simulation& sim, MPI_Comm comm);

struct RunSummary
{
    std::int64_t steps = 0;
    double wall_seconds = 0;
    double particle_steps_per_second = 0;
    std::size_t bonds_formed = 0, bonds_broken = 0;
    /// Most seconds and bytes any rank spent in ghost updates, migration and reductions of
    /// the decomposition (0 on one rank), and the repartitions done.
    double comm_seconds_max = 0;
    std::uint64_t comm_bytes_max = 0;
    std::size_t repartitions = 0;
    bool stopped_early = false; ///< ended by the deck's [stop] rule before its last step
    /// The signal (SIGTERM, SIGINT, SIGUSR1) that ended the run after a checkpoint, 0 if none.
    int interrupted_by = 0;
};

struct RunOptions
{
    std::filesystem::path out_dir;
    MPI_Comm comm = MPI_COMM_NULL;
    bool quiet = false; ///< no progress lines
    /// Continue from this checkpoint (empty: start from the deck). Outputs already in out_dir
    /// are continued after the checkpoint's step.
    std::filesystem::path restart;
};

/// Runs the deck to its end and writes every output into options.out_dir.
RunSummary runDeck(deck::Deck d, const RunOptions& options);

} // namespace stalkdem
