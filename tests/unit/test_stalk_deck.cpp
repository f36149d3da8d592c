/// \file
/// The [[stalk]] and [stop] deck tables through deck::parseDeck: a specimen given by
/// internode + length lands centred on that internode's mid-length in the frame of
/// origin / axis / long_axis (checked against sections interpolated by hand here), its masses
/// follow rind_density / pith_density, and bad input stops with an InputError whose message
/// names the deck and the key.

#include "deck/deck.hpp"
#include "support/deck_error.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <string>
#include <vector>

namespace
{

using stalkdem::InputError;
using stalkdem::Vec3;

constexpr double kPi = std::numbers::pi;

/// Four materials (three stalk tissues and steel), every pair with an interaction.
std::string head()
{
    std::string s = R"([simulation]
dt = 1e-7
steps = 10

)";
    const std::vector<std::string> names = {"lower", "upper", "pith", "steel"};
    for (const auto& n : names)
        s += fmt::format("[[materials]]\nname = \"{}\"\nyoungs_modulus = 1e7\npoisson_ratio = "
                         "0.3\ndensity = {}\n\n",
                         n, n == "steel" ? 7800 : 500);
    for (std::size_t i = 0; i < names.size(); ++i)
        for (std::size_t j = i; j < names.size(); ++j)
            s += fmt::format("[[interactions]]\nmaterials = [\"{}\", \"{}\"]\nrestitution = "
                             "0.5\nfriction = 0.3\n\n",
                             names[i], names[j]);
    return s;
}

/// Three internodes 100, 150, 120 mm; mid-lengths 50, 175, 310 mm.
const std::string kStalkKeys = R"(radius = "2 mm"
internode_lengths = ["100 mm", "150 mm", "120 mm"]
long_diameters = ["24 mm", "20 mm", "18 mm"]
short_diameters = ["20 mm", "17 mm", "15 mm"]
lower_skin = "lower"
upper_skin = "upper"
pulp = "pith"
first_upper_internode = 3
)";

/// Hand-computed section (long, short diameter, m) of that stalk at s m from the root end.
std::pair<double, double> diametersAt(double s)
{
    if (s <= 0.175) // between the mid-lengths of internodes 1 (50 mm) and 2 (175 mm)
    {
        const double f = (s - 0.050) / 0.125;
        return {0.024 - f * 0.004, 0.020 - f * 0.003};
    }
    const double f = (s - 0.175) / 0.135; // internodes 2 and 3 (310 mm)
    return {0.020 - f * 0.002, 0.017 - f * 0.002};
}

stalkdem::deck::Deck parse(const std::string& text)
{
    return stalkdem::deck::parseDeck(text, "stalk.toml", {}, STALKDEM_SOURCE_DIR);
}

std::string errorOf(const std::string& text)
{
    return stalkdem::test::deckErrorOf(text, "stalk.toml", STALKDEM_SOURCE_DIR);
}

/// The message names the deck file and the full key (e.g. "stalk[0].internode").
void expectNames(const std::string& message, const std::string& key)
{
    EXPECT_NE(message.find("stalk.toml:"), std::string::npos) << message;
    EXPECT_NE(message.find("'" + key + "'"), std::string::npos)
        << "missing key '" << key << "' in:\n"
        << message;
}

TEST(StalkDeck, InternodeSpecimenInItsFrame)
{
    // A 40 mm specimen centred on internode 2 (mid-length 175 mm: cut [155, 195] mm), its
    // axis along x and its long axis along y, starting at x = 10 mm.
    const auto d = parse(head() + "[[stalk]]\n" + kStalkKeys + R"(internode = 2
length = "40 mm"
origin = ["10 mm", "5 mm", "-3 mm"]
axis = [2, 0, 0]
long_axis = [0, 1, 0]
group = "specimen"
velocity = [0, 0, -0.5]
)");
    const auto& p = d.setup.particles;
    ASSERT_GT(p.size(), 100u);
    const double r = 2e-3, x0 = 0.010, y0 = 0.005, z0 = -0.003;
    double xmin = 1e9, xmax = -1e9;
    // Per layer (x): the largest |y| is the long semi-axis less r (phase 0 puts a particle on
    // the long axis); every centre is inside the shrunk ellipse of that section.
    std::map<long, double> max_y_of_layer;
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        const Vec3 x = p.position[i];
        xmin = std::min(xmin, x.x());
        xmax = std::max(xmax, x.x());
        const double s = 0.155 + (x.x() - x0);
        const auto [dl, ds] = diametersAt(s);
        const double a = 0.5 * dl - r, b = 0.5 * ds - r;
        EXPECT_LE(std::pow((x.y() - y0) / a, 2) + std::pow((x.z() - z0) / b, 2), 1 + 1e-9)
            << "particle " << i << " at " << x.transpose();
        auto& m = max_y_of_layer[std::lround(x.x() * 1e6)];
        m = std::max(m, std::abs(x.y() - y0) / a);
        EXPECT_EQ(p.velocity[i], Vec3(0, 0, -0.5));
        EXPECT_EQ(p.group[i], 0);
    }
    // Sphere surfaces span exactly [origin, origin + 40 mm] along the axis (10 layers at 4 mm).
    EXPECT_NEAR(xmin - r, x0, 1e-12);
    EXPECT_NEAR(xmax + r, x0 + 0.040, 1e-12);
    EXPECT_EQ(max_y_of_layer.size(), 10u);
    for (const auto& [key, m] : max_y_of_layer)
        EXPECT_NEAR(m, 1.0, 1e-9) << "layer at x = " << key << " um";
    ASSERT_EQ(d.setup.group_names.size(), 1u);
    EXPECT_EQ(d.setup.group_names[0], "specimen");
    // Internode 2 < first_upper_internode 3: skins are "lower", none "upper".
    const auto& names = d.setup.material_names;
    std::map<std::string, int> count;
    for (int m : p.material)
        count[names[m]] += 1;
    EXPECT_GT(count["lower"], 0);
    EXPECT_GT(count["pith"], 0);
    EXPECT_EQ(count["upper"], 0);
    // The check report's note names the stalk and its internode.
    ASSERT_EQ(d.notes.size(), 1u);
    EXPECT_NE(d.notes[0].find("stalk[0]"), std::string::npos) << d.notes[0];
    EXPECT_NE(d.notes[0].find("internode  2:"), std::string::npos) << d.notes[0];
    EXPECT_NE(d.notes[0].find("10 layers"), std::string::npos) << d.notes[0];
}

TEST(StalkDeck, CutAndDefaultFrame)
{
    // cut = [start, end] with the default frame: axis z, long axis x, origin 0.
    // 20 mm of internode 3 (250 to 370 mm): floor((20 - 4) / 4) + 1 = 5 layers, upper skin.
    const auto d = parse(head() + "[[stalk]]\n" + kStalkKeys + "cut = [\"260 mm\", \"280 mm\"]\n");
    const auto& p = d.setup.particles;
    ASSERT_GT(p.size(), 0u);
    const auto& names = d.setup.material_names;
    std::map<long, int> layers;
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        const Vec3 x = p.position[i];
        EXPECT_GT(x.z(), 0.0);
        EXPECT_LT(x.z(), 0.020);
        layers[std::lround(x.z() * 1e6)] += 1;
        const auto [dl, ds] = diametersAt(0.260 + x.z());
        EXPECT_LE(std::pow(x.x() / (0.5 * dl - 2e-3), 2) + std::pow(x.y() / (0.5 * ds - 2e-3), 2),
                  1 + 1e-9);
        EXPECT_NE(names[p.material[i]], "lower") << "internode 3 has upper skin";
    }
    EXPECT_EQ(layers.size(), 5u);
    EXPECT_EQ(layers.begin()->first, 2000);   // first centre r = 2 mm above the cut
    EXPECT_EQ(layers.rbegin()->first, 18000); // last 2 mm below its end
}

TEST(StalkDeck, MassesFromRindAndPithDensities)
{
    // A uniform 20 x 16 mm stalk: every layer is its internode's mid-length section.
    const std::string keys = R"(radius = "2 mm"
internode_lengths = ["100 mm", "100 mm"]
long_diameters = ["20 mm", "20 mm"]
short_diameters = ["16 mm", "16 mm"]
lower_skin = "lower"
upper_skin = "upper"
pulp = "pith"
cut = ["30 mm", "70 mm"]
skin_thickness = "1.5 mm"
)";
    const auto d =
        parse(head() + "[[stalk]]\n" + keys + "rind_density = 1200\npith_density = 220\n");
    const auto& p = d.setup.particles;
    const double a = 0.010, b = 0.008, t = 0.0015, dz = 0.004, r = 0.002;
    const double rind = 1200 * kPi * (a * b - (a - t) * (b - t)) * dz; // per layer, kg
    const double pith = 220 * kPi * (a - t) * (b - t) * dz;
    std::map<long, std::pair<double, double>> per_layer;
    const int pith_index = 2;
    ASSERT_EQ(d.setup.material_names[pith_index], "pith");
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        auto& m = per_layer[std::lround(p.position[i].z() * 1e6)];
        (p.material[i] == pith_index ? m.second : m.first) += p.mass[i];
        EXPECT_NEAR(p.inertia[i], 0.4 * p.mass[i] * r * r, 1e-12 * p.inertia[i]);
    }
    EXPECT_EQ(per_layer.size(), 10u);
    for (const auto& [z, m] : per_layer)
    {
        EXPECT_NEAR(m.first, rind, 1e-9 * rind) << "layer at z = " << z << " um";
        EXPECT_NEAR(m.second, pith, 1e-9 * pith) << "layer at z = " << z << " um";
    }
    // One thickness per internode: the cut lies in internode 1, so its 1.5 mm gives the same
    // masses whatever internode 2's is.
    const auto swap = [](std::string text, const std::string& from, const std::string& to)
    { return text.replace(text.find(from), from.size(), to); };
    std::string per_internode =
        swap(keys, R"(skin_thickness = "1.5 mm")", R"(skin_thickness = ["1.5 mm", "3 mm"])");
    const auto d2 =
        parse(head() + "[[stalk]]\n" + per_internode + "rind_density = 1200\npith_density = 220\n");
    ASSERT_EQ(d2.setup.particles.mass.size(), p.mass.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        EXPECT_EQ(d2.setup.particles.mass[i], p.mass[i]);
    per_internode = swap(per_internode, R"(["1.5 mm", "3 mm"])", R"(["3 mm", "1.5 mm"])");
    const auto d3 =
        parse(head() + "[[stalk]]\n" + per_internode + "rind_density = 1200\npith_density = 220\n");
    EXPECT_NE(d3.setup.particles.mass[0], p.mass[0]) << "internode 1 takes the first thickness";
    const auto bad = errorOf(head() + "[[stalk]]\n" + keys.substr(0, keys.find("skin_thickness")) +
                             "skin_thickness = [\"1 mm\", \"1 mm\", \"1 mm\"]\n");
    expectNames(bad, "stalk[0].skin_thickness");
    EXPECT_NE(bad.find("one per internode"), std::string::npos) << bad;

    // Without the densities each particle weighs its material's density (500) times its volume.
    const auto plain = parse(head() + "[[stalk]]\n" + keys);
    const double m0 = 500 * 4.0 / 3.0 * kPi * r * r * r;
    for (double m : plain.setup.particles.mass)
        EXPECT_NEAR(m, m0, 1e-12 * m0);
}

TEST(StalkDeck, StalkKeyErrors)
{
    const std::string base = head() + "[[stalk]]\n" + kStalkKeys;
    auto m = errorOf(base + "cut = [\"10 mm\", \"50 mm\"]\ninternode = 2\nlength = \"40 mm\"\n");
    expectNames(m, "stalk[0].internode");
    EXPECT_NE(m.find("not both"), std::string::npos) << m;

    m = errorOf(base + "internode = 4\nlength = \"40 mm\"\n");
    expectNames(m, "stalk[0].internode");
    EXPECT_NE(m.find("from 1 to 3"), std::string::npos) << m;
    expectNames(errorOf(base + "internode = 0\nlength = \"40 mm\"\n"), "stalk[0].internode");

    std::string text = head() + "[[stalk]]\n" + kStalkKeys;
    text.replace(text.find("upper_skin = \"upper\""), 20, "upper_skin = \"bark\"");
    m = errorOf(text);
    expectNames(m, "stalk[0].upper_skin");
    EXPECT_NE(m.find("unknown material \"bark\""), std::string::npos) << m;

    m = errorOf(base + "axis = [0, 1, 0]\nlong_axis = [0, -2, 0]\n");
    expectNames(m, "stalk[0].long_axis");
    EXPECT_NE(m.find("parallel"), std::string::npos) << m;

    m = errorOf(base + "axes_scale = [1.0, 0.9, 1.1]\n");
    expectNames(m, "stalk[0].axes_scale");

    m = errorOf(base + "packing = \"hcp\"\n");
    expectNames(m, "stalk[0].packing");
    EXPECT_NE(m.find("expected one of \"rings\", \"hex_core\""), std::string::npos) << m;

    text = head() + "[[stalk]]\n" + kStalkKeys;
    text.erase(text.find("internode_lengths"), text.find('\n', text.find("internode_lengths")) -
                                                   text.find("internode_lengths") + 1);
    ASSERT_EQ(text.find("internode_lengths"), std::string::npos);
    expectNames(errorOf(text), "stalk[0].internode_lengths");

    // An error of the builder itself is reported at the [[stalk]] table with its field.
    m = errorOf(base + "spacing = \"3 mm\"\n");
    expectNames(m, "stalk[0]");
    EXPECT_NE(m.find("spacing"), std::string::npos) << m;

    // The second table is named by its index.
    m = errorOf(base + "\n[[stalk]]\n" + kStalkKeys + "origin = [\"1 m\", 0, 0]\ninternode = 9\n" +
                "length = \"40 mm\"\n");
    expectNames(m, "stalk[1].internode");
}

/// A stalk between the compression plates with [stop] keys `stop`.
std::string stopDeck(const std::string& stop)
{
    return head() + "[[stalk]]\n" + kStalkKeys +
           R"(cut = ["0 mm", "20 mm"]
axis = [1, 0, 0]
long_axis = [0, 1, 0]
origin = [0, 0, "12 mm"]

[[bodies]]
name = "press"
material = "steel"
motion = "translation"
velocity = [0, 0, -1]
[[bodies.meshes]]
file = "runs/geometry/compression_upper.stl"
unit = "mm"

[stop]
)" + stop;
}

TEST(StalkDeck, StopRule)
{
    const auto d =
        parse(stopDeck("body = \"press\"\ndirection = [0, 0, 2]\nmin_peak = 5\nfraction = 0.25\n"
                       "hold_time = 1e-4\n"));
    EXPECT_TRUE(d.stop.enabled);
    EXPECT_EQ(d.stop.body, "press");
    EXPECT_NEAR((d.stop.direction - Vec3::UnitZ()).norm(), 0.0, 1e-15);
    EXPECT_EQ(d.stop.min_peak, 5.0);
    EXPECT_EQ(d.stop.fraction, 0.25);
    EXPECT_EQ(d.stop.hold_time, 1e-4);
    // Defaults: fraction 0.5, hold_time 0; and no [stop] leaves the rule off.
    const auto dflt = parse(stopDeck("body = \"press\"\nmin_peak = 5\n"));
    EXPECT_EQ(dflt.stop.fraction, 0.5);
    EXPECT_EQ(dflt.stop.hold_time, 0.0);
    EXPECT_EQ(dflt.stop.first_fracture_drop, 0.0);
    std::string text = stopDeck("");
    text.erase(text.find("[stop]"));
    EXPECT_FALSE(parse(text).stop.enabled);
    // The first-fracture form.
    const auto ff = parse(stopDeck("body = \"press\"\nmin_peak = 10\nfirst_fracture_drop = 0.1\n"
                                   "hold_time = 2e-3\n"));
    EXPECT_EQ(ff.stop.first_fracture_drop, 0.1);
    EXPECT_EQ(ff.stop.hold_time, 2e-3);
}

TEST(StalkDeck, StopRuleErrors)
{
    auto m = errorOf(stopDeck("body = \"hammer\"\nmin_peak = 5\n"));
    expectNames(m, "stop.body");
    EXPECT_NE(m.find("hammer"), std::string::npos) << m;

    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = 0\n")), "stop.min_peak");
    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = -3\n")), "stop.min_peak");
    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = 5\nfraction = 1\n")),
                "stop.fraction");
    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = 5\nfraction = 1.5\n")),
                "stop.fraction");
    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = 5\nhold_time = -1\n")),
                "stop.hold_time");
    expectNames(errorOf(stopDeck("body = \"press\"\nmin_peak = 5\ndirection = [0, 0, 0]\n")),
                "stop.direction");
    expectNames(errorOf(stopDeck("body = \"press\"\n")), "stop.min_peak");
    for (const char* drop : {"0", "1", "-0.1"})
        expectNames(errorOf(stopDeck(std::string("body = \"press\"\nmin_peak = 5\n") +
                                     "first_fracture_drop = " + drop + "\n")),
                    "stop.first_fracture_drop");
    // The two forms exclude each other.
    m = errorOf(
        stopDeck("body = \"press\"\nmin_peak = 5\nfraction = 0.5\nfirst_fracture_drop = 0.1\n"));
    expectNames(m, "stop.fraction");
    EXPECT_NE(m.find("first_fracture_drop"), std::string::npos) << m;
}

} // namespace
