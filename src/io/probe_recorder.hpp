#pragma once
/// \file
/// Records the deck's probes into probe_<name>.csv: particle kinematics and forces, pair
/// overlap and contact force, bond forces/moments/stresses, group resultants.

#include "deck/deck.hpp"
#include "decomposition/exact_reduce.hpp"
#include "io/csv_writer.hpp"
#include "sim/simulation.hpp"

#include <mpi.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

namespace stalkdem::io
{

class ProbeRecorder
{
  public:
    /// With `resume_time`, existing probe files are continued after that time (a restart).
    /// Collective over `comm`: each value is taken on the rank that owns it (a particle, or
    /// particle a of a pair or bond; group sums add every rank's share) and rank 0 writes.
    ProbeRecorder(const std::filesystem::path& dir, const std::vector<deck::ProbeSpec>& specs,
                  double dt, std::optional<double> resume_time = std::nullopt,
                  MPI_Comm comm = MPI_COMM_SELF);
    /// Writes a row for every probe due at this step (and always when `force` is set).
    /// Collective.
    void sample(const Simulation& sim, bool force = false);

  private:
    struct Probe
    {
        deck::ProbeSpec spec;
        std::int64_t every = 1;
        std::int64_t last = -1;
        std::unique_ptr<CsvWriter> csv;
    };
    void write(Probe& p, const Simulation& sim);
    /// The row of a pair or bond probe (collective; complete on rank 0 only).
    std::vector<double> pairRow(const Probe& p, const Simulation& sim) const;
    std::vector<Probe> _probes;
    MPI_Comm _comm;
    int _rank = 0;
    decomposition::ExactReducer _exact;
};

} // namespace stalkdem::io
