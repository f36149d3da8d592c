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
/// critical step and the deck/CLI did not allow it.
void checkTimeStep(const Simulation& sim, const deck::Deck& d);

/// Human-readable report for `stalkdem check`.
std::string checkReport(const Simulation& sim, const deck::Deck& d);

struct RunSummary
{
    std::int64_t steps = 0;
    double wall_seconds = 0;
    double particle_steps_per_second = 0;
    std::size_t bonds_formed = 0, bonds_broken = 0;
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
