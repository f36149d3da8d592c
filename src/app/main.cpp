/// stalkdem command line: `stalkdem run DECK [--out DIR] [--restart CHECKPOINT] [--set K=V]...`,
/// `stalkdem check DECK [--set KEY=VALUE]...`, `stalkdem geometry DECK [--out-dir DIR]
/// [--only FIXTURE]...`, `stalkdem effects`, `stalkdem gap ARGS...`, `--help`, `--version`.
/// MPI_COMM_WORLD appears here only; the library receives a communicator.

#include "deck/deck.hpp"
#include "deck/effects_deck.hpp"
#include "deck/geometry_deck.hpp"
#include "driver/run_driver.hpp"
#include "mesh_io/stl_io.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <mpi.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sys/wait.h>

namespace
{

struct Args
{
    std::string deck;
    std::string out;
    std::vector<std::string> sets;
    bool allow_unsafe_dt = false;
    bool quiet = false;
    std::string restart;
};

void addDeckOptions(CLI::App* cmd, Args& a)
{
    cmd->add_option("deck", a.deck, "deck file (TOML), see runs/README.md")->required();
    cmd->add_option("--set", a.sets,
                    "override a deck value, KEY=VALUE with a dotted TOML key "
                    "(e.g. simulation.dt=1e-7, materials.0.density=300); repeatable")
        ->take_all()
        ->allow_extra_args(false);
    cmd->add_flag("--allow-unsafe-dt", a.allow_unsafe_dt,
                  "accept a time step above simulation.max_dt_fraction of the critical step");
}

stalkdem::deck::Deck load(const Args& a)
{
    stalkdem::deck::Deck d = stalkdem::deck::loadDeck(a.deck, a.sets);
    if (a.allow_unsafe_dt)
        d.run.allow_unsafe_dt = true;
    return d;
}

int run(const Args& a, int rank)
{
    auto d = load(a);
    std::filesystem::path out = a.out;
    if (out.empty())
        out = std::filesystem::path("out") / std::filesystem::path(a.deck).stem();
    stalkdem::RunOptions opt{out, MPI_COMM_WORLD, a.quiet, a.restart};
    const auto s = stalkdem::runDeck(std::move(d), opt);
    if (rank == 0)
        fmt::print("stalkdem: {} steps in {:.3f} s wall, {:.4g} particle-steps/s, {} bonds formed, "
                   "{} broken; output in {}\n",
                   s.steps, s.wall_seconds, s.particle_steps_per_second, s.bonds_formed,
                   s.bonds_broken, out.string());
    // The shell's convention for a process ended by a signal, so that a batch script can tell
    // an interrupted run (continue it with --restart) from a finished one.
    return s.interrupted_by != 0 ? 128 + s.interrupted_by : 0;
}

int check(const Args& a, int rank)
{
    const auto d = load(a);
    stalkdem::Simulation sim(d.setup);
    if (rank == 0)
        fmt::print("{}", stalkdem::checkReport(sim, d));
    stalkdem::checkTimeStep(sim, d);
    if (rank == 0)
        fmt::print("deck is valid\n");
    return 0;
}

struct GeometryArgs
{
    std::string deck;
    std::string out_dir;
    std::vector<std::string> only;
};

/// Writes every fixture of a geometry deck as STL in mm (runs/geometry/README.md), one line
/// per file, then the fixtures' derived data (pivots, pin positions, mass properties).
int geometry(const GeometryArgs& a, int rank)
{
    const auto sets = stalkdem::deck::loadGeometryDeck(a.deck, a.only);
    std::filesystem::path dir = a.out_dir;
    if (dir.empty())
        dir = std::filesystem::path(a.deck).parent_path();
    if (dir.empty())
        dir = ".";
    if (rank != 0)
        return 0;
    std::filesystem::create_directories(dir);
    for (const auto& set : sets)
        for (const auto& part : set.parts)
        {
            const auto file = dir / part.file;
            stalkdem::mesh::writeStl(part.mesh, file, 1e-3);
            fmt::print("wrote {}: {} triangles, {}\n", file.string(), part.mesh.faces.size(),
                       part.closed ? "closed solid" : "open shell");
        }
    for (const auto& set : sets)
        for (const auto& note : set.notes)
            fmt::print("{}: {}\n", set.name, note);
    return 0;
}

/// `stalkdem gap ...`: the diagnosis is Python (postproc/ and runs/gap/, numpy and
/// matplotlib); the subcommand runs it with the system Python from the source tree the binary
/// was built from, so that it is found from any working directory.
int gap(const std::vector<std::string>& args, int rank)
{
    if (rank != 0)
        return 0;
    auto quoted = [](const std::string& a)
    {
        std::string q = "'";
        for (char c : a)
            q += c == '\'' ? std::string("'\\''") : std::string(1, c);
        return q + "'";
    };
    // The script runs its simulations with this executable unless STALKDEM says otherwise.
    std::error_code ec;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec)
        setenv("STALKDEM", self.c_str(), 0);
    std::string cmd = quoted("/usr/bin/python3") + " " +
                      quoted(std::string(STALKDEM_SOURCE_DIR) + "/runs/gap/gap.py");
    for (const auto& a : args)
        cmd += " " + quoted(a);
    const int status = std::system(cmd.c_str());
    return status == 0 ? 0 : (WIFEXITED(status) ? WEXITSTATUS(status) : 3);
}

/// Parses the command line and runs the chosen subcommand; returns the exit status.
int dispatch(int argc, char** argv, int rank)
{
    CLI::App app{"stalkdem: bonded-particle DEM for corn-stalk crushing"};
    app.set_version_flag("--version", std::string("stalkdem ") + STALKDEM_VERSION);
    app.require_subcommand(1);
    Args args;
    auto* run_cmd = app.add_subcommand("run", "run a deck and write its outputs");
    addDeckOptions(run_cmd, args);
    run_cmd->add_option("--out", args.out, "output folder (default: out/<deck name>)");
    run_cmd->add_flag("--quiet", args.quiet, "no progress lines");
    run_cmd->add_option("--restart", args.restart,
                        "continue from a checkpoint (e.g. DIR/checkpoint.h5) of this deck; the "
                        "outputs in --out continue after its step");
    auto* check_cmd = app.add_subcommand("check", "validate a deck, print counts and time steps");
    addDeckOptions(check_cmd, args);
    GeometryArgs geo;
    auto* geometry_cmd = app.add_subcommand(
        "geometry", "write the fixture STL files (mm) of a geometry deck, see runs/geometry/");
    geometry_cmd
        ->add_option("deck", geo.deck, "geometry deck (TOML), e.g. runs/geometry/fixtures.toml")
        ->required();
    geometry_cmd->add_option("--out-dir", geo.out_dir,
                             "folder for the STL files (default: the deck's folder)");
    geometry_cmd
        ->add_option("--only", geo.only,
                     "write only this fixture (a table of the deck); repeatable")
        ->take_all()
        ->allow_extra_args(false);
    app.add_subcommand("effects", "list the effects library ([[effects]] types of a deck)");
    auto* gap_cmd = app.add_subcommand(
        "gap", "sim-to-real gap diagnosis: runs runs/gap/gap.py of this source tree with the "
               "arguments that follow (`stalkdem gap --help` for its options)");
    gap_cmd->prefix_command();
    gap_cmd->set_help_flag();
    try
    {
        app.parse(argc, argv);
    }
    catch (const CLI::ParseError& e)
    {
        return rank == 0 ? app.exit(e) : 1;
    }
    if (geometry_cmd->parsed())
        return geometry(geo, rank);
    if (gap_cmd->parsed())
        return gap(gap_cmd->remaining(), rank);
    if (app.got_subcommand("effects"))
    {
        if (rank == 0)
            for (const auto& line : stalkdem::deck::effectCatalogue())
                fmt::print("{}\n", line);
        return 0;
    }
    return run_cmd->parsed() ? run(args, rank) : check(args, rank);
}

} // namespace

int main(int argc, char** argv)
{
    MPI_Init(&argc, &argv);
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    int rc = 0;
    try
    {
        spdlog::set_pattern("[%H:%M:%S] %v");
        // Progress lines reach a redirected log at once (a batch job's log is read while it runs).
        spdlog::flush_on(spdlog::level::info);
        rc = dispatch(argc, argv, rank);
    }
    catch (const stalkdem::InputError& e)
    {
        if (rank == 0)
            fmt::print(stderr, "error: {}\n", e.what());
        rc = 2;
    }
    catch (const std::exception& e)
    {
        fmt::print(stderr, "stalkdem: fatal (rank {}): {}\n", rank, e.what());
        // The other ranks may wait in a collective for this one: stop them all.
        if (size > 1)
            MPI_Abort(MPI_COMM_WORLD, 3);
        rc = 3;
    }
    catch (...)
    {
        rc = 3;
    }
    MPI_Finalize();
    return rc;
}
