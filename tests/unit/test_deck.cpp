/// \file
/// Deck parsing (deck/deck.hpp, deck/deck_table.hpp, deck/particle_sources.hpp): lengths with
/// units, error messages that name file:line and the dotted key, --set overrides, and the
/// particle sources [[particle]], [[lattice]], [[random_box]] and [[particle_file]].
/// Expected line numbers are found in the deck text by the test (lineOf), expected positions
/// and masses are computed here from the deck's numbers.

#include "deck/deck.hpp"
#include "deck/deck_table.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <string>
#include <vector>

namespace
{

using stalkdem::InputError;
using stalkdem::Vec3;
using stalkdem::deck::Deck;
using stalkdem::deck::parseDeck;
using stalkdem::deck::parseLength;

/// 1-based number of the first line of `text` that contains `needle` (0 if none).
int lineOf(const std::string& text, const std::string& needle)
{
    int line = 1;
    std::size_t start = 0;
    for (;;)
    {
        const std::size_t end = text.find('\n', start);
        if (text.substr(start, end == std::string::npos ? end : end - start).find(needle) !=
            std::string::npos)
            return line;
        if (end == std::string::npos)
            return 0;
        start = end + 1;
        ++line;
    }
}

/// A valid deck without particles: one material "wood" and its self-interaction.
const std::string kHead = R"([simulation]
dt = 1e-7
duration = 1e-6

[[materials]]
name = "wood"
youngs_modulus = 1e9
poisson_ratio = 0.3
density = 800

[[interactions]]
materials = ["wood", "wood"]
restitution = 0.5
friction = 0.4
)";

const std::string kOneParticle = R"(
[[particle]]
material = "wood"
radius = "2 mm"
position = [0, 0, 0]
)";

/// Parses `text` expecting an InputError whose message contains "<name>:<line>: key '<key>'".
void expectError(const std::string& text, int line, const std::string& key,
                 const std::vector<std::string>& overrides = {},
                 const std::filesystem::path& base = ".")
{
    ASSERT_GT(line, 0) << "test bug: line not found";
    const std::string want = "unit.toml:" + std::to_string(line) + ": key '" + key + "'";
    try
    {
        parseDeck(text, "unit.toml", overrides, base);
        ADD_FAILURE() << "no error; expected " << want;
    }
    catch (const InputError& e)
    {
        EXPECT_NE(std::string(e.what()).find(want), std::string::npos)
            << "message:\n"
            << e.what() << "\nexpected to contain: " << want;
    }
}

/// Message of the InputError that parsing throws ("" if none).
std::string errorOf(const std::string& text, const std::vector<std::string>& overrides = {},
                    const std::filesystem::path& base = ".")
{
    try
    {
        parseDeck(text, "unit.toml", overrides, base);
    }
    catch (const InputError& e)
    {
        return e.what();
    }
    return "";
}

double sphereMass(double rho, double r)
{
    return rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

/// A fresh temporary folder, removed at the end of the test.
class TempDir
{
  public:
    TempDir()
    {
        std::string tmpl =
            (std::filesystem::temp_directory_path() / "stalkdem_deck_XXXXXX").string();
        if (mkdtemp(tmpl.data()) == nullptr)
            throw std::runtime_error("mkdtemp failed");
        _path = tmpl;
    }
    ~TempDir() { std::filesystem::remove_all(_path); }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::filesystem::path& path() const { return _path; }
    void write(const std::string& name, const std::string& text) const
    {
        std::ofstream(_path / name) << text;
    }

  private:
    std::filesystem::path _path;
};

// ---------------------------------------------------------------------------------------
// Lengths

TEST(DeckLength, ParsesUnitsToMetres)
{
    // Exact decimal scalings; 1 ulp-level tolerance (EXPECT_DOUBLE_EQ: 4 ulps).
    EXPECT_DOUBLE_EQ(*parseLength("4 mm"), 4e-3);
    EXPECT_DOUBLE_EQ(*parseLength("4mm"), 4e-3);
    EXPECT_DOUBLE_EQ(*parseLength("1.1 mm"), 1.1e-3);
    EXPECT_DOUBLE_EQ(*parseLength("0.4 cm"), 4e-3);
    EXPECT_DOUBLE_EQ(*parseLength("4e-3 m"), 4e-3);
    EXPECT_DOUBLE_EQ(*parseLength("2 m"), 2.0);
    EXPECT_DOUBLE_EQ(*parseLength("40 um"), 4e-5);
    EXPECT_DOUBLE_EQ(*parseLength("40 \u00b5m"), 4e-5);
    EXPECT_DOUBLE_EQ(*parseLength("-3 mm"), -3e-3);
    EXPECT_DOUBLE_EQ(*parseLength(" 5 mm "), 5e-3);
}

TEST(DeckLength, RejectsWhatIsNotALength)
{
    for (const char* bad : {"4 furlongs", "4", "mm", "", "4 MM", "4 mm mm", "4 km", "four mm",
                            "nan mm", "inf m", "1e999 m"})
        EXPECT_FALSE(parseLength(bad).has_value()) << "'" << bad << "' parsed as a length";
}

TEST(DeckLength, ThroughADeck)
{
    std::string text = kHead + R"(
[[particle]]
material = "wood"
radius = "2 mm"
position = ["1 cm", "20 mm", 0.003]
[[particle]]
material = "wood"
radius = 0.0015
position = ["0.05 m", 0, "-4 mm"]
)";
    text.insert(text.find("duration"), "skin = \"250 um\"\n");
    const Deck d = parseDeck(text, "unit.toml");
    const auto& p = d.setup.particles;
    ASSERT_EQ(p.size(), 2u);
    EXPECT_DOUBLE_EQ(p.radius[0], 2e-3);
    EXPECT_DOUBLE_EQ(p.radius[1], 1.5e-3);
    EXPECT_DOUBLE_EQ(p.position[0].x(), 0.01);
    EXPECT_DOUBLE_EQ(p.position[0].y(), 0.02);
    EXPECT_DOUBLE_EQ(p.position[0].z(), 0.003);
    EXPECT_DOUBLE_EQ(p.position[1].x(), 0.05);
    EXPECT_DOUBLE_EQ(p.position[1].z(), -4e-3);
    EXPECT_DOUBLE_EQ(d.setup.skin, 2.5e-4);
    // mass from the material density: rho 4/3 pi r^3, 1e-12 relative
    EXPECT_NEAR(p.mass[0], sphereMass(800, 2e-3), 1e-12 * p.mass[0]);
}

TEST(DeckLength, BadUnitNamesLineAndKey)
{
    const std::string text = kHead + R"(
[[particle]]
material = "wood"
radius = "4 furlongs"
position = [0, 0, 0]
)";
    expectError(text, lineOf(text, "furlongs"), "particle[0].radius");
    const std::string nan_text = kHead + R"(
[[particle]]
material = "wood"
radius = "2 mm"
position = [0, "nan mm", 0]
)";
    expectError(nan_text, lineOf(nan_text, "nan mm"), "particle[0].position");
}

// ---------------------------------------------------------------------------------------
// Validation messages

TEST(DeckErrors, ValidDeckParses)
{
    const Deck d = parseDeck(kHead + kOneParticle, "unit.toml");
    EXPECT_EQ(d.setup.particles.size(), 1u);
    EXPECT_DOUBLE_EQ(d.setup.dt, 1e-7);
    EXPECT_EQ(d.run.steps, 10); // round(1e-6 / 1e-7)
    EXPECT_EQ(d.run.dt_location, "unit.toml:" + std::to_string(lineOf(kHead, "dt = ")));
}

TEST(DeckErrors, ImpossibleValues)
{
    auto with = [](const std::string& from, const std::string& to)
    {
        std::string t = kHead + kOneParticle;
        t.replace(t.find(from), from.size(), to);
        return t;
    };
    struct Case
    {
        std::string from, to, key;
    };
    const std::vector<Case> cases{
        {"poisson_ratio = 0.3", "poisson_ratio = 0.5", "materials[0].poisson_ratio"},
        {"poisson_ratio = 0.3", "poisson_ratio = -1", "materials[0].poisson_ratio"},
        {"poisson_ratio = 0.3", "poisson_ratio = 0.7", "materials[0].poisson_ratio"},
        {"density = 800", "density = -800", "materials[0].density"},
        {"density = 800", "density = 0", "materials[0].density"},
        {"youngs_modulus = 1e9", "youngs_modulus = -1e9", "materials[0].youngs_modulus"},
        {"restitution = 0.5", "restitution = 0", "interactions[0].restitution"},
        {"restitution = 0.5", "restitution = 1.2", "interactions[0].restitution"},
        {"restitution = 0.5", "restitution = nan", "interactions[0].restitution"},
        {"friction = 0.4", "friction = -0.4", "interactions[0].friction"},
        {"radius = \"2 mm\"", "radius = \"-2 mm\"", "particle[0].radius"},
        {"radius = \"2 mm\"", "radius = 0", "particle[0].radius"},
        {"dt = 1e-7", "dt = 0", "simulation.dt"},
        {"dt = 1e-7", "dt = -1e-7", "simulation.dt"},
        {"duration = 1e-6", "duration = -1e-6", "simulation.duration"},
        {"duration = 1e-6", "duration = 1e-6\nsteps = 10", "simulation.steps"},
        {"duration = 1e-6", "steps = -1", "simulation.steps"},
        {"material = \"wood\"", "material = \"oak\"", "particle[0].material"},
        {"materials = [\"wood\", \"wood\"]", "materials = [\"wood\"]", "interactions[0].materials"},
        // wrong types
        {"density = 800", "density = \"800\"", "materials[0].density"},
        {"duration = 1e-6", "steps = 10.0", "simulation.steps"},
        {"position = [0, 0, 0]", "position = [0, 0]", "particle[0].position"},
        {"position = [0, 0, 0]", "position = [0, true, 0]", "particle[0].position"},
        // unknown key
        {"density = 800", "density = 800\ncolour = \"red\"", "materials[0].colour"},
        {"dt = 1e-7", "dt = 1e-7\ntimestep = 1e-7", "simulation.timestep"},
    };
    for (const Case& c : cases)
    {
        SCOPED_TRACE(c.to);
        const std::string text = with(c.from, c.to);
        // the line of the new text's last line (the one that carries the error)
        const std::string last =
            c.to.substr(c.to.rfind('\n') == std::string::npos ? 0 : c.to.rfind('\n') + 1);
        expectError(text, lineOf(text, last), c.key);
    }
}

TEST(DeckParallel, KeysAndBounds)
{
    const std::string par = "\n[parallel]\nrebalance_threshold = 1.2\nrebalance_interval = 50\n"
                            "rebalance_payback = 2.5\ncell_size = \"10 mm\"\n";
    const Deck d = parseDeck(kHead + kOneParticle + par, "unit.toml");
    EXPECT_DOUBLE_EQ(d.parallel.rebalance_threshold, 1.2);
    EXPECT_EQ(d.parallel.rebalance_interval, 50);
    EXPECT_DOUBLE_EQ(d.parallel.rebalance_payback, 2.5);
    EXPECT_DOUBLE_EQ(d.parallel.cell_size, 0.01);
    EXPECT_DOUBLE_EQ(parseDeck(kHead + kOneParticle, "unit.toml").parallel.rebalance_payback, 1.0);
    struct Case
    {
        std::string line, key;
    };
    for (const Case& c :
         std::vector<Case>{{"rebalance_threshold = 0.9", "parallel.rebalance_threshold"},
                           {"rebalance_interval = 0", "parallel.rebalance_interval"},
                           {"rebalance_payback = -1", "parallel.rebalance_payback"},
                           {"rebalance_payback = nan", "parallel.rebalance_payback"}})
    {
        SCOPED_TRACE(c.line);
        const std::string text = kHead + kOneParticle + "\n[parallel]\n" + c.line + "\n";
        expectError(text, lineOf(text, c.line), c.key);
    }
}

TEST(DeckErrors, MissingKeysPointAtTheTable)
{
    std::string text = kHead + kOneParticle;
    text.erase(text.find("density = 800\n"), 14);
    expectError(text, lineOf(text, "[[materials]]"), "materials[0].density");

    text = kHead + kOneParticle;
    text.erase(text.find("dt = 1e-7\n"), 10);
    expectError(text, lineOf(text, "[simulation]"), "simulation.dt");

    text = kHead + kOneParticle;
    text.erase(text.find("duration = 1e-6\n"), 16);
    expectError(text, lineOf(text, "[simulation]"), "simulation");

    text = kHead + kOneParticle;
    text.erase(text.find("radius = \"2 mm\"\n"), 16);
    expectError(text, lineOf(text, "[[particle]]"), "particle[0].radius");
}

TEST(DeckErrors, UnknownTopLevelTableAndNoParticles)
{
    const std::string text = kHead + kOneParticle + "\n[outputs]\nsnapshots = false\n";
    expectError(text, lineOf(text, "[outputs]"), "outputs");
    const std::string none = errorOf(kHead);
    EXPECT_NE(none.find("creates no particles"), std::string::npos) << none;
}

TEST(DeckErrors, InteractionRowRequiredForEveryTouchingPair)
{
    const std::string text = kHead + R"(
[[materials]]
name = "steel"
youngs_modulus = 2e11
poisson_ratio = 0.3
density = 7850
)" + kOneParticle + R"(
[[particle]]
material = "steel"
radius = "2 mm"
position = [0.01, 0, 0]
)";
    const std::string msg = errorOf(text);
    EXPECT_NE(msg.find("key 'interactions'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("\"wood\", \"steel\""), std::string::npos) << msg;
}

TEST(DeckErrors, Probes)
{
    const std::string base = kHead + kOneParticle + R"(
[[particle]]
material = "wood"
radius = "2 mm"
position = [0.004, 0, 0]
)";
    const std::string unknown = base + "[[probes]]\nname = \"p\"\ntype = \"pair\"\nids = [1, 7]\n";
    expectError(unknown, lineOf(unknown, "ids = [1, 7]"), "probes[0].ids");
    const std::string same = base + "[[probes]]\nname = \"p\"\ntype = \"pair\"\nids = [2, 2]\n";
    expectError(same, lineOf(same, "ids = [2, 2]"), "probes[0].ids");
    const std::string three = base + "[[probes]]\nname = \"p\"\ntype = \"bond\"\nids = [1, 2, 1]\n";
    expectError(three, lineOf(three, "ids = [1, 2, 1]"), "probes[0].ids");
    const std::string type = base + "[[probes]]\nname = \"p\"\ntype = \"pears\"\nids = [1, 2]\n";
    expectError(type, lineOf(type, "pears"), "probes[0].type");
    const std::string ok = base + "[[probes]]\nname = \"p\"\ntype = \"pair\"\nids = [1, 2]\n";
    const Deck d = parseDeck(ok, "unit.toml");
    ASSERT_EQ(d.probes.size(), 1u);
    EXPECT_EQ(d.probes[0].ids, (std::vector<stalkdem::GlobalId>{1, 2}));
}

TEST(DeckErrors, TomlSyntaxErrorNamesLine)
{
    const std::string text = kHead + "density = = 3\n";
    const std::string msg = errorOf(text);
    const std::string want = "unit.toml:" + std::to_string(lineOf(text, "= = 3")) + ":";
    EXPECT_NE(msg.find(want), std::string::npos) << msg;
}

TEST(DeckOutput, DefaultsWithAndWithoutOutputTable)
{
    // duration 1e-6 s: snapshots every duration / 20, time series every duration / 1000,
    // whether or not an [output] table is present (runs/README.md).
    for (const std::string& extra : {std::string(), std::string("\n[output]\nsnapshots = true\n")})
    {
        const Deck d = parseDeck(kHead + kOneParticle + extra, "unit.toml");
        EXPECT_NEAR(d.output.snapshot_interval, 1e-6 / 20, 1e-20) << extra;
        EXPECT_NEAR(d.output.timeseries_interval, 1e-6 / 1000, 1e-22) << extra;
    }
}

// ---------------------------------------------------------------------------------------
// --set overrides

TEST(DeckOverrides, ChangeValuesWithDottedPaths)
{
    const Deck d =
        parseDeck(kHead + kOneParticle, "unit.toml",
                  {"simulation.dt=2e-7", "materials.0.density=2000", "particle.0.radius=3 mm",
                   "particle.0.position=[1, 2, 3]", "simulation.gravity=[0, 0, -9.81]"});
    EXPECT_DOUBLE_EQ(d.setup.dt, 2e-7);
    EXPECT_EQ(d.run.steps, 5); // round(1e-6 / 2e-7)
    EXPECT_DOUBLE_EQ(d.setup.materials[0].density, 2000);
    EXPECT_DOUBLE_EQ(d.setup.particles.radius[0], 3e-3);
    EXPECT_NEAR(d.setup.particles.mass[0], sphereMass(2000, 3e-3), 1e-12 * sphereMass(2000, 3e-3));
    EXPECT_EQ(d.setup.particles.position[0], Vec3(1, 2, 3));
    EXPECT_EQ(d.setup.gravity, Vec3(0, 0, -9.81));
}

TEST(DeckOverrides, LaterOverrideWinsAndNewTablesAreCreated)
{
    const Deck d =
        parseDeck(kHead + kOneParticle, "unit.toml",
                  {"simulation.dt=2e-7", "simulation.dt=5e-8", "output.snapshot_interval=1e-7"});
    EXPECT_DOUBLE_EQ(d.setup.dt, 5e-8);
    EXPECT_DOUBLE_EQ(d.output.snapshot_interval, 1e-7);
}

TEST(DeckOverrides, ValidatedLikeTheDeck)
{
    const std::string text = kHead + kOneParticle;
    auto contains = [&](const std::vector<std::string>& o, const std::string& part)
    {
        const std::string msg = errorOf(text, o);
        EXPECT_NE(msg.find(part), std::string::npos) << "override " << o.back() << " gave:\n"
                                                     << msg << "\nexpected: " << part;
    };
    contains({"materials.0.poisson_ratio=0.6"}, "key 'materials[0].poisson_ratio'");
    contains({"materials.0.density=-1"}, "key 'materials[0].density': expected a density > 0");
    contains({"simulation.dt=fast"}, "key 'simulation.dt': expected a number");
    contains({"simulation.dtt=1e-7"}, "key 'simulation.dtt': unknown key");
    contains({"materials.0.colour=red"}, "key 'materials[0].colour': unknown key");
    contains({"simulaton.dt=1e-7"}, "key 'simulaton': unknown key");
    contains({"simulation.steps=5"}, "key 'simulation.steps'");
    contains({"particle.0.radius=2 furlongs"}, "key 'particle[0].radius'");
    contains({"interactions.0.restitution=2"}, "key 'interactions[0].restitution'");
    // the location of an overridden value is the --set text
    contains({"materials.0.density=-1"}, "--set materials.0.density=-1:1:");
    // malformed
    contains({"simulation.dt"}, "expected KEY=VALUE");
    contains({"=1"}, "expected KEY=VALUE");
    contains({"materials.3.density=1"}, "index 3 out of range");
    contains({"materials.one.density=1"}, "'materials.one' is an array");
    contains({"simulation.dt.x=1"}, "'simulation.dt.x' is not a table");
    contains({"title=say \"hi"}, "--set title=say \"hi");
}

// ---------------------------------------------------------------------------------------
// Particle sources

TEST(DeckLattice, CountPositionsIdsAndMass)
{
    const std::string text = kHead + R"(
[[lattice]]
material = "wood"
radius = "1 mm"
origin = ["1 mm", 0, "-2 mm"]
counts = [3, 2, 4]
spacing = "2.5 mm"
group = "block"
)";
    const Deck d = parseDeck(text, "unit.toml");
    const auto& p = d.setup.particles;
    ASSERT_EQ(p.size(), 24u);
    std::size_t n = 0;
    // x fastest, then y, then z; ids 1.. in that order (runs/README.md)
    for (int k = 0; k < 4; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 3; ++i, ++n)
            {
                const Vec3 want(1e-3 + 2.5e-3 * i, 2.5e-3 * j, -2e-3 + 2.5e-3 * k);
                EXPECT_EQ(p.gid[n], n + 1);
                // 1e-15 m: a few ulps of millimetre coordinates
                EXPECT_LT((p.position[n] - want).norm(), 1e-15) << "site " << i << j << k;
                EXPECT_DOUBLE_EQ(p.radius[n], 1e-3);
                EXPECT_EQ(p.group[n], 0);
            }
    EXPECT_EQ(d.setup.group_names, std::vector<std::string>{"block"});
    EXPECT_NEAR(p.mass[0], sphereMass(800, 1e-3), 1e-12 * p.mass[0]);
}

TEST(DeckLattice, JitterIsBoundedAndDeterministicPerSeed)
{
    auto deck = [](int seed)
    {
        return kHead + R"(
[[lattice]]
material = "wood"
radius = "1 mm"
origin = [0, 0, 0]
counts = [5, 5, 5]
spacing = "3 mm"
jitter = "0.2 mm"
seed = )" + std::to_string(seed) +
               "\n";
    };
    const Deck a = parseDeck(deck(7), "unit.toml");
    const Deck b = parseDeck(deck(7), "unit.toml");
    const Deck c = parseDeck(deck(8), "unit.toml");
    ASSERT_EQ(a.setup.particles.size(), 125u);
    bool moved = false, differs = false;
    std::size_t n = 0;
    for (int k = 0; k < 5; ++k)
        for (int j = 0; j < 5; ++j)
            for (int i = 0; i < 5; ++i, ++n)
            {
                const Vec3 site(3e-3 * i, 3e-3 * j, 3e-3 * k);
                const Vec3 off = a.setup.particles.position[n] - site;
                EXPECT_LE(off.cwiseAbs().maxCoeff(), 0.2e-3 + 1e-15);
                moved |= off.norm() > 1e-6;
                EXPECT_EQ(a.setup.particles.position[n], b.setup.particles.position[n]);
                differs |= a.setup.particles.position[n] != c.setup.particles.position[n];
            }
    EXPECT_TRUE(moved) << "jitter had no effect";
    EXPECT_TRUE(differs) << "another seed gave the same positions";
}

TEST(DeckLattice, BadCounts)
{
    const std::string text = kHead + R"(
[[lattice]]
material = "wood"
radius = "1 mm"
origin = [0, 0, 0]
counts = [3, 0, 2]
)";
    expectError(text, lineOf(text, "counts"), "lattice[0].counts");
}

TEST(DeckIds, AutomaticIdsSkipExplicitOnesAndDuplicatesAreErrors)
{
    const std::string text = kHead + R"(
[[particle]]
id = 2
material = "wood"
radius = "1 mm"
position = [0, 0, 0.1]
[[lattice]]
material = "wood"
radius = "1 mm"
origin = [0, 0, 0]
counts = [3, 1, 1]
)";
    const Deck d = parseDeck(text, "unit.toml");
    EXPECT_EQ(d.setup.particles.gid, (std::vector<stalkdem::GlobalId>{2, 1, 3, 4}));

    const std::string dup = kHead + R"(
[[particle]]
id = 5
material = "wood"
radius = "1 mm"
position = [0, 0, 0]
[[particle]]
id = 5
material = "wood"
radius = "1 mm"
position = [0.1, 0, 0]
)";
    const std::string msg = errorOf(dup);
    EXPECT_NE(msg.find("particle id 5 is used twice"), std::string::npos) << msg;
    EXPECT_NE(msg.find("key 'particle[1].id'"), std::string::npos) << msg;
}

std::string randomBoxDeck(int count, int seed)
{
    return kHead + R"(
[[random_box]]
material = "wood"
radius = "1 mm"
min = [0, 0, 0]
max = ["20 mm", "15 mm", "10 mm"]
count = )" +
           std::to_string(count) + "\nseed = " + std::to_string(seed) + "\n";
}

TEST(DeckRandomBox, NoOverlapsInsideTheBoxDeterministicPerSeed)
{
    const Deck a = parseDeck(randomBoxDeck(150, 3), "unit.toml");
    const Deck b = parseDeck(randomBoxDeck(150, 3), "unit.toml");
    const Deck c = parseDeck(randomBoxDeck(150, 4), "unit.toml");
    const auto& p = a.setup.particles;
    ASSERT_EQ(p.size(), 150u);
    const double r = 1e-3;
    const Vec3 lo(0, 0, 0), hi(0.020, 0.015, 0.010);
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        EXPECT_EQ(p.gid[i], i + 1);
        EXPECT_TRUE(((p.position[i].array() - r) >= lo.array()).all()) << "particle " << i;
        EXPECT_TRUE(((p.position[i].array() + r) <= hi.array()).all()) << "particle " << i;
        for (std::size_t j = i + 1; j < p.size(); ++j)
            EXPECT_GE((p.position[i] - p.position[j]).norm(), 2 * r)
                << "particles " << i << " and " << j << " overlap";
    }
    EXPECT_EQ(p.position, b.setup.particles.position) << "same seed, different positions";
    EXPECT_NE(p.position, c.setup.particles.position) << "another seed, same positions";
}

TEST(DeckRandomBox, ImpossibleCountIsAnError)
{
    // Centres lie in an 18 x 13 x 8 mm box, so 1000 spheres of 1 mm radius would fill
    // 1000 * 4/3 pi mm^3 / (20 * 15 * 10 mm^3) = 140 % of the whole box: impossible.
    const std::string text = randomBoxDeck(1000, 1);
    expectError(text, lineOf(text, "count = 1000"), "random_box[0].count");
}

TEST(DeckParticleFile, ReadsCsvWithScaleIdsAndComments)
{
    TempDir dir;
    dir.write("grains.csv", "# grains in mm\n"
                            "x, y, z, radius, id, vx\n"
                            "1, 2, 3, 0.5, 10, 0.25\n"
                            "\n"
                            "# a comment between rows\n"
                            "4.5,5,6,1.5,11,-1\n");
    const std::string text = kHead + R"(
[[particle_file]]
path = "grains.csv"
material = "wood"
length_scale = 1e-3
group = "grains"
)";
    const Deck d = parseDeck(text, "unit.toml", {}, dir.path());
    const auto& p = d.setup.particles;
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p.gid, (std::vector<stalkdem::GlobalId>{10, 11}));
    // positions and radii scaled from mm, velocities not (m/s); 1e-15 m tolerance
    EXPECT_LT((p.position[0] - Vec3(1e-3, 2e-3, 3e-3)).norm(), 1e-15);
    EXPECT_LT((p.position[1] - Vec3(4.5e-3, 5e-3, 6e-3)).norm(), 1e-15);
    EXPECT_DOUBLE_EQ(p.radius[0], 0.5e-3);
    EXPECT_DOUBLE_EQ(p.radius[1], 1.5e-3);
    EXPECT_DOUBLE_EQ(p.velocity[0].x(), 0.25);
    EXPECT_DOUBLE_EQ(p.velocity[1].x(), -1.0);
    EXPECT_EQ(p.group[0], 0);
    EXPECT_EQ(d.setup.group_names, std::vector<std::string>{"grains"});
}

TEST(DeckParticleFile, BadRowsNameFileAndLine)
{
    TempDir dir;
    const std::string text = kHead + R"(
[[particle_file]]
path = "bad.csv"
material = "wood"
)";
    const std::string csv_path = (dir.path() / "bad.csv").string();
    struct Case
    {
        std::string csv;
        int line;
        std::string part;
    };
    const std::vector<Case> cases{
        {"x,y,z,radius\n0,0,0,0.001\n0.01,zero,0,0.001\n", 3, "column 'y': expected a number"},
        {"x,y,z,radius\n# ok\n0,0,0,0.001\n0.01,0,0\n", 4, "expected 4 columns, found 3"},
        {"x,y,z\n0,0,0\n", 1, "header lacks column 'radius'"},
        {"x,y,z,radius\n0,0,0,-0.001\n", 2, "radius must be > 0"},
        {"x,y,z,radius,material\n0,0,0,0.001,wood\n0.01,0,0,0.001,oak\n", 3,
         "unknown material \"oak\""},
        {"x,y,z,radius,id\n0,0,0,0.001,0\n", 2, "id must be >= 1"},
        {"x,y,z,radius\n0,0,0,0.001x\n", 2, "column 'radius': expected a number"},
    };
    for (const Case& c : cases)
    {
        SCOPED_TRACE(c.csv);
        dir.write("bad.csv", c.csv);
        const std::string msg = errorOf(text, {}, dir.path());
        const std::string want = csv_path + ":" + std::to_string(c.line) + ": ";
        EXPECT_NE(msg.find(want), std::string::npos) << msg << "\nexpected: " << want;
        EXPECT_NE(msg.find(c.part), std::string::npos) << msg << "\nexpected: " << c.part;
    }
    // a file that is not there: the deck key is named
    const std::string missing =
        kHead + "\n[[particle_file]]\npath = \"nope.csv\"\nmaterial = \"wood\"\n";
    expectError(missing, lineOf(missing, "nope.csv"), "particle_file[0].path", {}, dir.path());
}

} // namespace
