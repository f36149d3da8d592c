#include "driver/run_driver.hpp"

#include "driver/first_fracture_watch.hpp"

#include "decomposition/exact_reduce.hpp"
#include "decomposition/mpi_domain.hpp"
#include "sim/state_codec.hpp"

#include "driver/interrupt.hpp"
#include "io/body_writer.hpp"
#include "io/checkpoint.hpp"
#include "io/csv_writer.hpp"
#include "io/probe_recorder.hpp"
#include "io/snapshot_writer.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <tuple>

namespace stalkdem
{

namespace
{

const char* modeName(BondBreakMode m)
{
    switch (m)
    {
    case BondBreakMode::kTensile:
        return "tensile";
    case BondBreakMode::kShear:
        return "shear";
    case BondBreakMode::kSeparation:
        return "separation";
    default:
        return "intact";
    }
}

std::int64_t everySteps(double interval, double dt)
{
    return interval <= 0 ? 1 : std::max<std::int64_t>(1, std::llround(interval / dt));
}

std::string duration(double s)
{
    if (!std::isfinite(s))
        return "?";
    const long t = std::lround(s);
    return t >= 3600 ? fmt::format("{}h{:02}m", t / 3600, (t / 60) % 60)
                     : fmt::format("{}m{:02}s", t / 60, t % 60);
}

/// Per-body columns, prefixed "<body>_": load from the particles, motion, energies, work.
const std::vector<std::string> kBodyColumns = {
    "fx", "fy", "fz",    "tx",    "ty",      "tz",        "torque_axis",      "dx",
    "dy", "dz", "angle", "omega", "kinetic", "potential", "work_on_particles"};

std::vector<std::string> timeseriesColumns(const Simulation& sim)
{
    std::vector<std::string> c = {"time",
                                  "step",
                                  "kinetic_translational",
                                  "kinetic_rotational",
                                  "potential",
                                  "contact_elastic",
                                  "bond_elastic",
                                  "dissipated",
                                  "external_work",
                                  "energy_balance",
                                  "contacts",
                                  "bonds_intact",
                                  "bonds_broken",
                                  "body_contacts"};
    for (std::size_t b = 0; b < sim.bodies().size(); ++b)
        for (const auto& col : kBodyColumns)
            c.push_back(sim.bodies().spec(b).name + "_" + col);
    const Setup& st = sim.setup();
    if (st.feed.enabled)
        c.insert(c.end(), {"held_particles", "held_mass"});
    if (st.outflow.enabled)
        c.insert(c.end(), {"retired_particles", "retired_mass"});
    for (const MonitorPlane& m : st.monitors)
        c.insert(c.end(), {m.name + "_particles_past", m.name + "_mass_past"});
    return c;
}

/// Feed, outflow and monitors over all ranks: counts and exact mass sums, first times are
/// minima. The same bits on any rank count.
struct ZoneView
{
    std::uint64_t held = 0, retired = 0;
    double held_mass = 0, retired_mass = 0, first_retired = 0;
    std::vector<std::uint64_t> past;
    std::vector<double> past_mass, first_time;
};

ZoneView zoneView(const Simulation& sim, MPI_Comm comm, decomposition::ExactReducer& reducer)
{
    const ZoneReport z = sim.zones();
    const std::size_t nm = z.monitors.size();
    std::vector<std::uint64_t> counts = {z.held, z.retired};
    std::vector<ExactSum> masses = {z.held_mass, z.retired_mass};
    std::vector<double> firsts = {z.first_retired};
    for (const auto& m : z.monitors)
    {
        counts.push_back(m.past);
        masses.push_back(m.past_mass);
        firsts.push_back(m.first_time);
    }
    MPI_Allreduce(MPI_IN_PLACE, counts.data(), static_cast<int>(counts.size()), MPI_UINT64_T,
                  MPI_SUM, comm);
    MPI_Allreduce(MPI_IN_PLACE, firsts.data(), static_cast<int>(firsts.size()), MPI_DOUBLE, MPI_MIN,
                  comm);
    reducer.reduce(masses);
    ZoneView v;
    v.held = counts[0];
    v.retired = counts[1];
    v.held_mass = masses[0].value();
    v.retired_mass = masses[1].value();
    v.first_retired = firsts[0];
    for (std::size_t k = 0; k < nm; ++k)
    {
        v.past.push_back(counts[2 + k]);
        v.past_mass.push_back(masses[2 + k].value());
        v.first_time.push_back(firsts[1 + k]);
    }
    return v;
}

/// What the outputs report, summed over the ranks (each rank counts what it owns).
struct GlobalView
{
    EnergyReport energy;
    std::uint64_t particles = 0, contacts = 0, body_contacts = 0, broken = 0;
    BondCounts bonds;
};

GlobalView globalView(const Simulation& sim, MPI_Comm comm)
{
    const EnergyReport e = sim.energies();
    double d[7] = {e.kinetic_translational, e.kinetic_rotational, e.potential,    e.contact_elastic,
                   e.bond_elastic,          e.dissipated,         e.external_work};
    const BondCounts b = sim.bondCounts();
    std::uint64_t u[9] = {sim.particles().n_owned,
                          sim.activeContacts(),
                          sim.bodyContacts(),
                          sim.brokenBonds(),
                          b.intact,
                          b.tensile,
                          b.shear,
                          b.separation,
                          b.discharged};
    MPI_Allreduce(MPI_IN_PLACE, d, 7, MPI_DOUBLE, MPI_SUM, comm);
    MPI_Allreduce(MPI_IN_PLACE, u, 9, MPI_UINT64_T, MPI_SUM, comm);
    GlobalView v;
    v.energy = {d[0], d[1], d[2], d[3], d[4], d[5], d[6]};
    v.particles = u[0];
    v.contacts = u[1];
    v.body_contacts = u[2];
    v.broken = u[3];
    v.bonds = {u[4], u[5], u[6], u[7], u[8]};
    return v;
}

TimeStepReport globalTimeStep(const Simulation& sim, MPI_Comm comm)
{
    const TimeStepReport ts = sim.timeStepReport();
    double d[2] = {ts.rayleigh, ts.bond};
    MPI_Allreduce(MPI_IN_PLACE, d, 2, MPI_DOUBLE, MPI_MIN, comm);
    return {d[0], d[1]};
}

class Timeseries
{
  public:
    Timeseries(const std::filesystem::path& dir, const Simulation& sim,
               const std::optional<io::CsvResume>& resume)
        : _csv(dir / "timeseries.csv", timeseriesColumns(sim), resume)
    {
    }
    void write(const Simulation& sim, const GlobalView& g, const ZoneView& z)
    {
        const EnergyReport& e = g.energy;
        std::vector<double> row = {sim.time(),
                                   double(sim.stepCount()),
                                   e.kinetic_translational,
                                   e.kinetic_rotational,
                                   e.potential,
                                   e.contact_elastic,
                                   e.bond_elastic,
                                   e.dissipated,
                                   e.external_work,
                                   e.mechanical() + e.dissipated - e.external_work,
                                   double(g.contacts),
                                   double(g.bonds.intact),
                                   double(g.broken),
                                   double(g.body_contacts)};
        for (std::size_t b = 0; b < sim.bodies().size(); ++b)
        {
            const mesh::BodyReport r = sim.bodies().report(b);
            row.insert(row.end(),
                       {r.force.x(), r.force.y(), r.force.z(), r.torque.x(), r.torque.y(),
                        r.torque.z(), r.torque_axis, r.displacement.x(), r.displacement.y(),
                        r.displacement.z(), r.angle, r.angular_velocity, r.kinetic, r.potential,
                        r.work_on_particles});
        }
        if (sim.setup().feed.enabled)
            row.insert(row.end(), {double(z.held), z.held_mass});
        if (sim.setup().outflow.enabled)
            row.insert(row.end(), {double(z.retired), z.retired_mass});
        for (std::size_t k = 0; k < z.past.size(); ++k)
            row.insert(row.end(), {double(z.past[k]), z.past_mass[k]});
        _csv.row(row);
    }

  private:
    io::CsvWriter _csv;
};

/// The "planes", "feed" and "outflow" entries of summary.json (empty without any), each with
/// its plane, so that a reader needs no deck.
std::string zonesJson(const Simulation& sim, const ZoneView& z)
{
    auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.17g}", v) : "null"; };
    auto plane = [&](const OrientedPlane& p)
    {
        return fmt::format("\"point\": [{}, {}, {}], \"normal\": [{}, {}, {}]", num(p.point.x()),
                           num(p.point.y()), num(p.point.z()), num(p.normal.x()), num(p.normal.y()),
                           num(p.normal.z()));
    };
    const Setup& st = sim.setup();
    std::string out;
    if (!st.monitors.empty())
    {
        std::vector<std::string> entries;
        for (std::size_t k = 0; k < st.monitors.size(); ++k)
            entries.push_back(
                fmt::format("    \"{}\": {{\"first_time\": {}, \"particles_past\": {}, "
                            "\"mass_past\": {}, {}}}",
                            st.monitors[k].name, num(z.first_time[k]), z.past[k],
                            num(z.past_mass[k]), plane(st.monitors[k].plane)));
        out += fmt::format("  \"planes\": {{\n{}\n  }},\n", fmt::join(entries, ",\n"));
    }
    if (!st.effects.applied.empty())
    {
        std::vector<std::string> entries;
        for (const EffectRecord& e : st.effects.applied)
            entries.push_back(
                fmt::format("{{\"type\": \"{}\", \"magnitude\": {}}}", e.type, num(e.magnitude)));
        out += fmt::format("  \"effects\": [{}],\n", fmt::join(entries, ", "));
    }
    if (st.feed.enabled)
        out += fmt::format("  \"feed\": {{\"held_particles\": {}, \"held_mass\": {}, {}}},\n",
                           z.held, num(z.held_mass), plane(st.feed.release));
    if (st.outflow.enabled)
        out += fmt::format("  \"outflow\": {{\"retired_particles\": {}, \"retired_mass\": {}, "
                           "\"first_time\": {}, {}}},\n",
                           z.retired, num(z.retired_mass), num(z.first_retired),
                           plane(st.outflow.plane));
    return out;
}

std::string summaryJson(const Simulation& sim, const deck::Deck& d, const RunSummary& s,
                        std::size_t ranks, const GlobalView& g, const TimeStepReport& ts,
                        const ZoneView& z)
{
    const EnergyReport& e = g.energy;
    auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.17g}", v) : "null"; };
    std::string deck_file;
    for (char c : d.file)
    {
        if (c == '\\' || c == '"')
            deck_file += '\\';
        deck_file += c;
    }
    return fmt::format(
        "{{\n  \"stalkdem_version\": \"{}\",\n  \"deck\": \"{}\",\n  \"ranks\": {},\n"
        "  \"particles\": {},\n  \"steps\": {},\n  \"time\": {},\n  \"dt\": {},\n"
        "  \"dt_rayleigh\": {},\n  \"dt_bond\": {},\n  \"dt_fraction_of_critical\": {},\n"
        "  \"bonds_formed\": {},\n  \"bonds_intact\": {},\n  \"bonds_broken\": {},\n"
        "  \"bonds_broken_tensile\": {},\n  \"bonds_broken_shear\": {},\n"
        "  \"bonds_broken_separation\": {},\n  \"bonds_discharged\": {},\n"
        "  \"contacts\": {},\n  \"neighbor_builds\": {},\n"
        "  \"wall_seconds\": {},\n  \"particle_steps_per_second\": {},\n"
        "  \"particle_steps_per_second_per_core\": {},\n  \"communication_seconds_max\": {},\n"
        "  \"communication_bytes_max\": {},\n  \"repartitions\": {},\n  \"stopped_early\": {},\n"
        "  \"interrupted_by\": {},\n{}  \"energy\": {{\n"
        "    \"kinetic_translational\": {},\n    \"kinetic_rotational\": {},\n"
        "    \"potential\": {},\n    \"contact_elastic\": {},\n    \"bond_elastic\": {},\n"
        "    \"dissipated\": {},\n    \"external_work\": {}\n  }}\n}}\n",
        STALKDEM_VERSION, deck_file, ranks, g.particles, s.steps, num(sim.time()), num(sim.dt()),
        num(ts.rayleigh), num(ts.bond), num(sim.dt() / ts.critical()), g.bonds.total(),
        g.bonds.intact, g.broken, g.bonds.tensile, g.bonds.shear, g.bonds.separation,
        g.bonds.discharged, g.contacts, sim.neighborBuilds(), num(s.wall_seconds),
        num(s.particle_steps_per_second), num(s.particle_steps_per_second / double(ranks)),
        num(s.comm_seconds_max), s.comm_bytes_max, s.repartitions,
        s.stopped_early ? "true" : "false",
        s.interrupted_by != 0 ? fmt::format("\"{}\"", Interrupts::name(s.interrupted_by)) : "null",
        zonesJson(sim, z), num(e.kinetic_translational), num(e.kinetic_rotational),
        num(e.potential), num(e.contact_elastic), num(e.bond_elastic), num(e.dissipated),
        num(e.external_work));
}

} // namespace

void checkTimeStep(const Simulation& sim, const deck::Deck& d, MPI_Comm comm)
{
    const TimeStepReport ts = globalTimeStep(sim, comm);
    const double frac = sim.dt() / ts.critical();
    if (frac > d.run.max_dt_fraction && !d.run.allow_unsafe_dt)
        throw InputError(fmt::format(
            "{}: key 'simulation.dt': the time step {:.4g} s is {:.3g} of the critical step "
            "{:.4g} s (Rayleigh {:.4g} s, bonds {:.4g} s), above simulation.max_dt_fraction = {}; "
            "lower dt, or set simulation.allow_unsafe_dt = true (or --allow-unsafe-dt)",
            d.run.dt_location.empty() ? d.file : d.run.dt_location, sim.dt(), frac, ts.critical(),
            ts.rayleigh, ts.bond, d.run.max_dt_fraction));
}

/// One line per body: triangles, motion, mass data.
std::string bodyLines(const Simulation& sim)
{
    static const char* const kinds[] = {"fixed", "translation", "rotation", "pivot"};
    std::string out;
    for (std::size_t b = 0; b < sim.bodies().size(); ++b)
    {
        const mesh::BodySpec& s = sim.bodies().spec(b);
        out += fmt::format("body            {}: {} triangles, {}", s.name, s.mesh.faces.size(),
                           kinds[static_cast<int>(s.motion.kind)]);
        if (s.motion.mass > 0)
            out += fmt::format(", mass {:.6g} kg, I about axis {:.6g} kg m^2", s.motion.mass,
                               s.motion.inertia);
        out += "\n";
    }
    return out;
}

std::string checkReport(const Simulation& sim, const deck::Deck& d)
{
    const TimeStepReport ts = sim.timeStepReport();
    std::string notes;
    for (const auto& n : d.notes)
        notes += n + "\n";
    return notes +
           fmt::format(
               "deck            {}\nmaterials       {}\nparticles       {}\nbonds           {}{}\n"
               "walls           {}\n{}probes          {}\ncritical dt     {:.6g} s (Rayleigh "
               "{:.6g} s, "
               "bonds {:.6g} s)\ntime step       {:.6g} s = {:.4f} of critical (limit {})\n"
               "steps           {} ({:.6g} s simulated)\n",
               d.file, d.setup.material_names.size(), sim.particles().n_owned,
               sim.previewBondCount(),
               d.setup.bonding.enabled && d.setup.bonding.time > 0
                   ? fmt::format(" (form at t = {} s)", d.setup.bonding.time)
                   : "",
               d.setup.walls.size(), bodyLines(sim), d.probes.size(), ts.critical(), ts.rayleigh,
               ts.bond, sim.dt(), sim.dt() / ts.critical(), d.run.max_dt_fraction, d.run.steps,
               double(d.run.steps) * sim.dt());
}

namespace
{

/// The deck's [stop] rule. Body loads are exact sums and equal on every rank, so every rank
/// reaches the same decision without communicating. A plane's first crossing is a minimum over
/// the ranks (a collective), looked up at the first step and then every floor(delay / dt) steps
/// until it has happened: the crossing is then known before `delay` has passed, so the run
/// stops at the same step as with a look in every step, restarted or not.
/// The first-fracture form watches the recorded time-series rows (their load and global
/// broken-bond count), so a run it stops has the rows from which postproc reads the first
/// fracture exactly as the whole run would. After a restart it watches from the restart on;
/// its running maximum is then no larger, so it can stop later than without one, never earlier.
class StopRule
{
  public:
    StopRule(const deck::StopSpec& spec, const Simulation& sim)
        : _spec(spec), _fracture(spec.first_fracture_drop, spec.min_peak)
    {
        _poll_every =
            std::max<std::int64_t>(1, static_cast<std::int64_t>(std::floor(spec.delay / sim.dt())));
        for (std::size_t b = 0; b < sim.bodies().size(); ++b)
            if (sim.bodies().spec(b).name == spec.body)
                _body = b;
        for (std::size_t k = 0; k < sim.setup().monitors.size(); ++k)
            if (sim.setup().monitors[k].name == spec.plane)
                _monitor = k;
    }

    bool due(const Simulation& sim, MPI_Comm comm)
    {
        if (!_spec.enabled)
            return false;
        if (!_spec.plane.empty())
            return planeDue(sim, comm);
        if (_spec.first_fracture_drop > 0)
            return _fracture.seen() && sim.time() >= _fracture.time() + _spec.hold_time;
        const double time = sim.time();
        const double load = sim.bodies().report(_body).force.dot(_spec.direction);
        _peak = std::max(_peak, load);
        if (_peak < _spec.min_peak || load >= _spec.fraction * _peak)
        {
            _below_since = -1;
            return false;
        }
        if (_below_since < 0)
            _below_since = time;
        return time - _below_since >= _spec.hold_time;
    }

    /// A time-series row, with the broken bonds of all ranks (`broken`), for the
    /// first-fracture form.
    void observeRow(const Simulation& sim, std::uint64_t broken)
    {
        if (_spec.enabled && _spec.first_fracture_drop > 0)
            _fracture.row(sim.time(), sim.bodies().report(_body).force.dot(_spec.direction),
                          broken);
    }

    /// What made the run stop, for the log.
    std::string reason() const
    {
        if (!_spec.plane.empty())
            return fmt::format("{:.6g} s after the first crossing of plane {} at {:.6g} s",
                               _spec.delay, _spec.plane, _first);
        if (_spec.first_fracture_drop > 0)
            return fmt::format("{:.6g} s after the first fracture at {:.6g} s (the load on {} "
                               "fell {} below its running maximum {:.6g} N, bonds broken since)",
                               _spec.hold_time, _fracture.time(), _spec.body,
                               _spec.first_fracture_drop, _fracture.peak());
        return fmt::format("the load on {} fell below {} of its peak {:.6g} N", _spec.body,
                           _spec.fraction, _peak);
    }

  private:
    bool planeDue(const Simulation& sim, MPI_Comm comm)
    {
        if (!std::isfinite(_first) && (!_polled || sim.stepCount() % _poll_every == 0))
        {
            _first = sim.firstPast(_monitor);
            MPI_Allreduce(MPI_IN_PLACE, &_first, 1, MPI_DOUBLE, MPI_MIN, comm);
            _polled = true;
        }
        return std::isfinite(_first) && sim.time() >= _first + _spec.delay;
    }

    deck::StopSpec _spec;
    std::size_t _body = 0, _monitor = 0;
    std::int64_t _poll_every = 1;
    bool _polled = false;
    double _peak = 0, _below_since = -1;
    double _first = std::numeric_limits<double>::infinity();
    FirstFractureWatch _fracture;
};

/// Continues `sim` from the checkpoint; every mismatch with the deck is an InputError naming
/// the checkpoint file.
void restoreFrom(Simulation& sim, const deck::Deck& d, const std::filesystem::path& file)
{
    const SimulationState state = io::readCheckpoint(file);
    if (state.step > d.run.steps)
        throw InputError(fmt::format("{}: the checkpoint is at step {}, past the deck's last step "
                                     "{} (raise simulation.steps or duration)",
                                     file.string(), state.step, d.run.steps));
    try
    {
        sim.restore(state);
    }
    catch (const std::invalid_argument& e)
    {
        throw InputError(
            fmt::format("{}: does not belong to deck {}: {}", file.string(), d.file, e.what()));
    }
}

/// When to write checkpoints: every N steps, every T seconds of wall time (rank 0's clock),
/// when any rank has received an interrupt signal (Interrupts), and at the end. The ranks
/// agree through one small reduction every kCheckSteps steps.
class CheckpointPolicy
{
  public:
    CheckpointPolicy(const deck::OutputSpec& o, MPI_Comm comm)
        : _steps(o.checkpoint_steps), _wall(o.checkpoint_wall_interval),
          _at_end(o.checkpoint_at_end), _comm(comm), _last(std::chrono::steady_clock::now())
    {
    }
    bool due(std::int64_t step, bool last)
    {
        _interrupt = 0;
        bool yes = (last && _at_end) || (_steps > 0 && step % _steps == 0);
        // A collective, so it is looked at only every kCheckSteps steps, not in every step;
        // also where a step interval is due, or a signal would never be seen with one of 100.
        constexpr std::int64_t kCheckSteps = 100;
        if (step % kCheckSteps == 0)
        {
            int flags[2] = {0, Interrupts::received()};
            if (_wall > 0 && _rank0)
                flags[0] = std::chrono::duration<double>(std::chrono::steady_clock::now() - _last)
                               .count() >= _wall;
            MPI_Allreduce(MPI_IN_PLACE, flags, 2, MPI_INT, MPI_MAX, _comm);
            _interrupt = flags[1];
            yes = yes || flags[0] != 0 || _interrupt != 0;
        }
        return taken(yes);
    }
    /// The signal that made this step's due() true (the largest number among the ranks'), or
    /// 0: the run ends after that checkpoint.
    int interrupt() const { return _interrupt; }

  private:
    /// Starts the wall-time interval again when a checkpoint is taken.
    bool taken(bool yes)
    {
        if (yes)
            _last = std::chrono::steady_clock::now();
        return yes;
    }

    static bool rankZero(MPI_Comm comm)
    {
        int rank = 0;
        MPI_Comm_rank(comm, &rank);
        return rank == 0;
    }

    std::int64_t _steps;
    double _wall;
    bool _at_end;
    MPI_Comm _comm;
    bool _rank0 = rankZero(_comm);
    int _interrupt = 0;
    std::chrono::steady_clock::time_point _last;
};

} // namespace

namespace
{

/// Every rank's bytes on rank 0, one span per rank (empty elsewhere).
struct Gathered
{
    codec::Bytes bytes;
    std::vector<int> count, displ;
    std::span<const std::byte> of(int r) const
    {
        return {bytes.data() + displ[r], static_cast<std::size_t>(count[r])};
    }
};

Gathered gatherBytes(MPI_Comm comm, std::span<const std::byte> mine, const char* what)
{
    int size = 1, rank = 0;
    MPI_Comm_size(comm, &size);
    MPI_Comm_rank(comm, &rank);
    if (mine.size() > static_cast<std::size_t>(INT_MAX))
        throw std::runtime_error(fmt::format("{}: one rank's share exceeds 2 GiB", what));
    const int n = static_cast<int>(mine.size());
    Gathered g;
    g.count.assign(size, 0);
    g.displ.assign(size, 0);
    MPI_Gather(&n, 1, MPI_INT, g.count.data(), 1, MPI_INT, 0, comm);
    std::size_t total = 0;
    for (int r = 0; r < size && rank == 0; ++r)
    {
        g.displ[r] = static_cast<int>(total);
        total += static_cast<std::size_t>(g.count[r]);
    }
    if (total > static_cast<std::size_t>(INT_MAX))
        throw std::runtime_error(fmt::format("{}: the gathered data exceed 2 GiB", what));
    g.bytes.resize(total);
    MPI_Gatherv(mine.data(), n, MPI_BYTE, g.bytes.data(), g.count.data(), g.displ.data(), MPI_BYTE,
                0, comm);
    return g;
}

} // namespace

SimulationState gatherState(const Simulation& sim, MPI_Comm comm)
{
    int size = 1, rank = 0;
    MPI_Comm_size(comm, &size);
    MPI_Comm_rank(comm, &rank);
    if (size == 1)
        return codec::merge({sim.state()});
    codec::Bytes mine;
    codec::pack(sim.state(), mine);
    const Gathered all = gatherBytes(comm, mine, "checkpoint");
    if (rank != 0)
        return {};
    std::vector<SimulationState> parts;
    for (int r = 0; r < size; ++r)
    {
        std::size_t off = 0;
        parts.push_back(codec::unpack(all.of(r), off));
    }
    return codec::merge(std::move(parts));
}

namespace
{

/// The bond-break events of every rank on rank 0, in (time, id_a, id_b) order: the order one
/// rank reports them in.
std::vector<BondBreakEvent> gatherEvents(std::vector<BondBreakEvent> mine, MPI_Comm comm)
{
    int size = 1;
    MPI_Comm_size(comm, &size);
    if (size > 1)
    {
        const Gathered all = gatherBytes(comm, std::as_bytes(std::span(mine)), "break events");
        mine.resize(all.bytes.size() / sizeof(BondBreakEvent));
        std::memcpy(static_cast<void*>(mine.data()), all.bytes.data(), all.bytes.size());
    }
    std::sort(mine.begin(), mine.end(),
              [](const BondBreakEvent& x, const BondBreakEvent& y)
              { return std::tie(x.time, x.a, x.b) < std::tie(y.time, y.a, y.b); });
    return mine;
}

std::unique_ptr<decomposition::MpiDomain> makeDomain(const deck::Deck& d, MPI_Comm comm)
{
    int size = 1;
    MPI_Comm_size(comm, &size);
    if (size == 1)
        return nullptr;
    decomposition::MpiDomainOptions o;
    o.rebalance_threshold = d.parallel.rebalance_threshold;
    o.rebalance_interval = d.parallel.rebalance_interval;
    o.rebalance_payback = d.parallel.rebalance_payback;
    o.min_cell_size = d.parallel.cell_size;
    return std::make_unique<decomposition::MpiDomain>(comm, o);
}

} // namespace

RunSummary runDeck(deck::Deck d, const RunOptions& opt)
{
    // From here on SIGTERM, SIGINT and SIGUSR1 end the run with a checkpoint at the first
    // check of the time loop (CheckpointPolicy), also when they come during the setup.
    const Interrupts interrupts;
    int nranks = 1, rank = 0;
    MPI_Comm_size(opt.comm, &nranks);
    MPI_Comm_rank(opt.comm, &rank);
    const std::unique_ptr<decomposition::MpiDomain> domain = makeDomain(d, opt.comm);
    Simulation sim(d.setup, domain.get());
    checkTimeStep(sim, d, opt.comm);
    const bool restarted = !opt.restart.empty();
    if (restarted)
        restoreFrom(sim, d, opt.restart);
    const std::int64_t first = sim.stepCount();
    if (rank == 0)
        std::filesystem::create_directories(opt.out_dir);
    MPI_Barrier(opt.comm);
    // After a restart the outputs continue: rows and snapshots past the checkpoint go.
    const auto resume = [&](std::size_t column, double last) {
        return restarted ? std::optional<io::CsvResume>(io::CsvResume{column, last}) : std::nullopt;
    };
    // The text outputs are rank 0's; the values in them are reduced over the ranks.
    std::optional<Timeseries> series;
    std::optional<io::CsvWriter> breaks;
    if (rank == 0)
    {
        series.emplace(opt.out_dir, sim, resume(1, double(first)));
        breaks.emplace(opt.out_dir / "broken_bonds.csv",
                       std::vector<std::string>{"time", "x", "y", "z", "id_a", "id_b", "mode",
                                                "sigma_max", "tau_max"},
                       resume(0, sim.time()));
    }
    io::ProbeRecorder probes(opt.out_dir, d.probes, sim.dt(),
                             restarted ? std::optional<double>(sim.time()) : std::nullopt,
                             opt.comm);
    std::unique_ptr<SnapshotWriter> snaps;
    std::unique_ptr<BodyWriter> body_snaps;
    if (d.output.snapshots)
    {
        snaps = std::make_unique<SnapshotWriter>(opt.comm, opt.out_dir);
        body_snaps = std::make_unique<BodyWriter>(opt.comm, opt.out_dir, sim.bodies());
        if (restarted)
        {
            snaps->resume(first);
            body_snaps->resume(first);
        }
    }
    const std::int64_t snap_every = d.output.snapshot_interval > 0
                                        ? everySteps(d.output.snapshot_interval, sim.dt())
                                        : std::max<std::int64_t>(1, d.run.steps);
    const std::int64_t series_every = everySteps(d.output.timeseries_interval, sim.dt());
    CheckpointPolicy checkpoints(d.output, opt.comm);
    // One exact-sum reducer (an MPI type and op) for the run's rows, not one per row.
    decomposition::ExactReducer reducer(opt.comm);
    std::size_t repartitions = 0;
    StopRule stop_rule(d.stop, sim);
    auto record = [&](bool last)
    {
        const std::int64_t s = sim.stepCount();
        const bool series_due = s % series_every == 0 || last;
        if (series_due)
        {
            const GlobalView g = globalView(sim, opt.comm);
            const ZoneView z = zoneView(sim, opt.comm, reducer); // collective
            if (series)
                series->write(sim, g, z);
            stop_rule.observeRow(sim, g.broken);
        }
        probes.sample(sim, last);
        if (snaps && (s % snap_every == 0 || last))
        {
            snaps->write(s, sim.time(), sim.particles(), sim.bonds());
            body_snaps->write(s, sim.time(), sim.bodies());
        }
        if (domain)
            for (const RebalanceEvent& ev : domain->takeRebalanceEvents())
            {
                ++repartitions;
                if (rank == 0 && !opt.quiet)
                    spdlog::info("step {}: repartitioned, load imbalance {:.3f} -> {:.3f}, {} "
                                 "particles moved, {:.3f} s",
                                 ev.step, ev.imbalance_before, ev.imbalance_after, ev.moved,
                                 ev.seconds);
            }
        // Break events are gathered (a collective) only when written: with the time-series
        // rows, before a checkpoint and at the end; each rank keeps its own until then.
        const bool checkpoint = checkpoints.due(s, last);
        if (series_due || checkpoint)
            for (const auto& ev : gatherEvents(sim.takeBreakEvents(), opt.comm))
                breaks->rowText(
                    fmt::format("{:.17g},{:.17g},{:.17g},{:.17g},{},{},{},{:.17g},{:.17g}", ev.time,
                                ev.position.x(), ev.position.y(), ev.position.z(), ev.a, ev.b,
                                modeName(ev.mode), ev.sigma_max, ev.tau_max));
        // after the outputs of this step, so that a restart finds them complete up to here
        if (checkpoint)
        {
            const SimulationState state = gatherState(sim, opt.comm);
            if (rank == 0)
                io::writeCheckpoint(opt.out_dir / "checkpoint.h5", state, d.file);
        }
    };
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto last_progress = t0;
    if (!restarted)
        record(d.run.steps == 0);
    std::int64_t end = d.run.steps;
    int interrupted = 0;
    for (std::int64_t s = first; s < d.run.steps; ++s)
    {
        sim.step();
        const bool stop = stop_rule.due(sim, opt.comm);
        record(s + 1 == d.run.steps || stop);
        if (stop)
        {
            end = s + 1;
            if (rank == 0 && !opt.quiet)
                spdlog::info("step {}: stopped by [stop]: {}", end, stop_rule.reason());
            break;
        }
        if (checkpoints.interrupt() != 0 && s + 1 < d.run.steps)
        {
            end = s + 1;
            interrupted = checkpoints.interrupt();
            if (rank == 0) // also with --quiet: the user must know how to go on
                spdlog::warn("step {} (t = {:.9g} s): {} received, checkpoint written to {}; "
                             "continue with --restart {}",
                             end, sim.time(), Interrupts::name(interrupted),
                             (opt.out_dir / "checkpoint.h5").string(),
                             (opt.out_dir / "checkpoint.h5").string());
            break;
        }
        // Rank 0's clock decides, every kProgressCheckSteps steps (a collective), so that the
        // bonds-broken count can be summed over the ranks.
        constexpr std::int64_t kProgressCheckSteps = 100;
        if (opt.quiet || (s + 1) % kProgressCheckSteps != 0)
            continue;
        const auto now = clock::now();
        int due = std::chrono::duration<double>(now - last_progress).count() >=
                  d.output.progress_interval;
        MPI_Bcast(&due, 1, MPI_INT, 0, opt.comm);
        if (!due)
            continue;
        const ZoneReport zr = sim.zones();
        std::uint64_t counts[3] = {sim.brokenBonds(), zr.held, zr.retired};
        MPI_Allreduce(MPI_IN_PLACE, counts, 3, MPI_UINT64_T, MPI_SUM, opt.comm);
        const std::uint64_t broken = counts[0];
        if (rank == 0)
        {
            const double wall = std::chrono::duration<double>(now - t0).count();
            const double eta = wall / double(s + 1 - first) * double(d.run.steps - s - 1);
            std::string flow;
            if (d.setup.feed.enabled)
                flow += fmt::format("  held {}", counts[1]);
            if (d.setup.outflow.enabled)
                flow += fmt::format("  discharged {}", counts[2]);
            spdlog::info("step {}/{} ({:.1f}%)  t = {:.6g} s  wall {}  ETA {}  bonds broken {}{}",
                         s + 1, d.run.steps, 100.0 * double(s + 1) / double(d.run.steps),
                         sim.time(), duration(wall), duration(eta), broken, flow);
        }
        last_progress = now;
    }
    const GlobalView g = globalView(sim, opt.comm);
    const TimeStepReport ts = globalTimeStep(sim, opt.comm);
    const ZoneView zone_view = zoneView(sim, opt.comm, reducer);
    RunSummary out;
    out.steps = end - first;
    out.stopped_early = end < d.run.steps && interrupted == 0;
    out.interrupted_by = interrupted;
    out.wall_seconds = std::chrono::duration<double>(clock::now() - t0).count();
    MPI_Allreduce(MPI_IN_PLACE, &out.wall_seconds, 1, MPI_DOUBLE, MPI_MAX, opt.comm);
    out.particle_steps_per_second =
        out.wall_seconds > 0 ? double(g.particles) * double(out.steps) / out.wall_seconds : 0.0;
    out.bonds_formed = g.bonds.total();
    out.bonds_broken = g.broken;
    out.repartitions = repartitions;
    if (domain)
    {
        out.comm_seconds_max = domain->commSeconds();
        out.comm_bytes_max = domain->bytesSent();
        MPI_Allreduce(MPI_IN_PLACE, &out.comm_seconds_max, 1, MPI_DOUBLE, MPI_MAX, opt.comm);
        MPI_Allreduce(MPI_IN_PLACE, &out.comm_bytes_max, 1, MPI_UINT64_T, MPI_MAX, opt.comm);
    }
    if (rank == 0)
        io::writeFileAtomically(
            opt.out_dir / "summary.json",
            summaryJson(sim, d, out, static_cast<std::size_t>(nranks), g, ts, zone_view));
    return out;
}

} // namespace stalkdem
