#pragma once
/// \file
/// TOML decks: parse, validate and turn into a Setup plus run, output and probe settings.
/// Every key, its unit and default is documented in runs/README.md.

#include "sim/setup.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace stalkdem::deck
{

enum class ProbeType
{
    kParticle, ///< position, velocity, angular velocity, force of each listed particle
    kPair,     ///< overlap and contact force of a particle pair
    kBond,     ///< forces, moments and stresses of the bond between two particles
    kGroup,    ///< summed force and mean position/velocity of a particle group
};

struct ProbeSpec
{
    std::string name;
    ProbeType type = ProbeType::kParticle;
    std::vector<GlobalId> ids; ///< one or more (particle), exactly two (pair, bond)
    int group = -1;            ///< group index (group probes)
    double interval = 0;       ///< s
};

struct RunSpec
{
    std::int64_t steps = 0;
    double max_dt_fraction = 0.4; ///< dt must not exceed this fraction of the critical step
    bool allow_unsafe_dt = false;
    std::string dt_location; ///< "file:line" of simulation.dt, for the time-step check
};

struct OutputSpec
{
    double snapshot_interval = 0;   ///< s, 0 = first and last state only
    double timeseries_interval = 0; ///< s
    double progress_interval = 5;   ///< s of wall time between progress lines
    bool snapshots = true;
    std::int64_t checkpoint_steps = 0;      ///< a checkpoint every this many steps (0: none)
    double checkpoint_wall_interval = 1800; ///< s of wall time between checkpoints (0: none)
    bool checkpoint_at_end = true;
};

/// [parallel]: how the decomposition rebalances (used on more than one rank).
struct ParallelSpec
{
    double rebalance_threshold = 1.1;      ///< repartition when max/mean compute time exceeds this
    std::int64_t rebalance_interval = 200; ///< fewest steps between two repartitions
    double rebalance_payback = 1.0;        ///< lost time / last repartition's time before the next
    double cell_size = 0;                  ///< m, smallest decomposition cell (0: the range)
};

/// [stop]: end a fracture test once the load on a body has dropped after its peak, so a
/// run does not simulate the press travel left after the specimen has failed.
struct StopSpec
{
    bool enabled = false;
    std::string body;               ///< name of a [[bodies]] entry
    Vec3 direction = Vec3::UnitZ(); ///< the load is the body force along this unit vector
    double min_peak = 0;            ///< N: the rule is armed once the load has exceeded this
    double fraction = 0.5;          ///< stop when the load stays below fraction * peak ...
    double hold_time = 0;           ///< ... for this long (s)
    /// > 0: stop `hold_time` after the first fracture instead, the first time-series row where
    /// the load is this fraction below its running maximum with bonds broken since that
    /// maximum's row (postproc's observables.first_fracture_samples, applied as the rows come)
    double first_fracture_drop = 0;
    std::string
        plane;        ///< or: name of a [[planes]] monitor; stop `delay` s after its first crossing
    double delay = 0; ///< s
    std::string location; ///< "file:line" of [stop], for messages
};

struct Deck
{
    std::string file; ///< for messages
    Setup setup;
    RunSpec run;
    OutputSpec output;
    ParallelSpec parallel;
    StopSpec stop;
    std::vector<ProbeSpec> probes;
    std::vector<std::string> notes; ///< what the particle builders report (stalk sections)
};

/// Reads and validates a deck file; `overrides` are "dotted.key=VALUE" strings (--set).
Deck loadDeck(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});

/// Same from text; `name` stands for the file in messages, `base_dir` resolves relative paths.
Deck parseDeck(const std::string& text, const std::string& name,
               const std::vector<std::string>& overrides = {},
               const std::filesystem::path& base_dir = ".");

} // namespace stalkdem::deck
