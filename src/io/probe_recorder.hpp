#pragma once
/// \file
/// Records the deck's probes into probe_<name>.csv: particle kinematics and forces, pair
/// overlap and contact force, bond forces/moments/stresses, group resultants.

#include "deck/deck.hpp"
#include "io/csv_writer.hpp"
#include "sim/simulation.hpp"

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
    ProbeRecorder(const std::filesystem::path& dir, const std::vector<deck::ProbeSpec>& specs,
                  double dt, std::optional<double> resume_time = std::nullopt);
    /// Writes a row for every probe due at this step (and always when `force` is set).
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
    std::vector<Probe> _probes;
};

} // namespace stalkdem::io
