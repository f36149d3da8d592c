#include "deck/geometry_deck.hpp"

#include "deck/deck_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <climits>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>

namespace stalkdem::deck
{

namespace
{

int count(const DeckTable& t, const std::string& key, int fallback)
{
    const std::int64_t v = t.integer(key, fallback);
    if (v < INT_MIN || v > INT_MAX)
        t.fail(key, fmt::format("expected a small integer, got {}", v));
    return static_cast<int>(v);
}

/// The generator's range checks, reported at the offending key of the table.
void report(const DeckTable& t, const std::vector<mesh::ParamProblem>& list)
{
    if (!list.empty())
        t.fail(list.front().key, list.front().message);
}

mesh::ImpactTesterParams readImpactTester(const DeckTable& t)
{
    mesh::ImpactTesterParams p;
    p.segments = count(t, "segments", p.segments);
    p.pivot = t.lengthVec3("pivot", p.pivot);
    p.arm_length = t.length("arm_length", p.arm_length);
    p.arm_overhang = t.length("arm_overhang", p.arm_overhang);
    p.arm_width = t.length("arm_width", p.arm_width);
    p.arm_thickness = t.length("arm_thickness", p.arm_thickness);
    p.head_width = t.length("head_width", p.head_width);
    p.head_thickness = t.length("head_thickness", p.head_thickness);
    p.head_height = t.length("head_height", p.head_height);
    p.density = t.number("density", p.density);
    p.clamp_width = t.length("clamp_width", p.clamp_width);
    p.clamp_depth = t.length("clamp_depth", p.clamp_depth);
    p.clamp_height = t.length("clamp_height", p.clamp_height);
    p.bore_diameter = t.length("bore_diameter", p.bore_diameter);
    p.bore_depth = t.length("bore_depth", p.bore_depth);
    p.base_width = t.length("base_width", p.base_width);
    p.base_depth = t.length("base_depth", p.base_depth);
    p.base_thickness = t.length("base_thickness", p.base_thickness);
    p.stalk_protrusion = t.length("stalk_protrusion", p.stalk_protrusion);
    t.finish();
    report(t, mesh::problems(p));
    return p;
}

mesh::BendingParams readBending(const DeckTable& t)
{
    mesh::BendingParams p;
    p.segments = count(t, "segments", p.segments);
    p.span = t.length("span", p.span);
    p.support_diameter = t.length("support_diameter", p.support_diameter);
    p.press_diameter = t.length("press_diameter", p.press_diameter);
    p.rod_length = t.length("rod_length", p.rod_length);
    p.press_bottom = t.length("press_bottom", p.press_bottom);
    t.finish();
    report(t, mesh::problems(p));
    return p;
}

mesh::CompressionParams readCompression(const DeckTable& t)
{
    mesh::CompressionParams p;
    p.plate_length = t.length("plate_length", p.plate_length);
    p.plate_width = t.length("plate_width", p.plate_width);
    p.plate_thickness = t.length("plate_thickness", p.plate_thickness);
    p.gap = t.length("gap", p.gap);
    t.finish();
    report(t, mesh::problems(p));
    return p;
}

mesh::CrusherParams readCrusher(const DeckTable& t)
{
    mesh::CrusherParams p;
    p.chamber_segments = count(t, "chamber_segments", p.chamber_segments);
    p.rotor_segments = count(t, "rotor_segments", p.rotor_segments);
    p.pin_segments = count(t, "pin_segments", p.pin_segments);
    p.hole_segments = count(t, "hole_segments", p.hole_segments);
    p.chamber_diameter = t.length("chamber_diameter", p.chamber_diameter);
    p.chamber_width = t.length("chamber_width", p.chamber_width);
    p.inlet_x_min = t.length("inlet_x_min", p.inlet_x_min);
    p.inlet_x_max = t.length("inlet_x_max", p.inlet_x_max);
    p.inlet_top = t.length("inlet_top", p.inlet_top);
    p.inlet_lid_z = t.length("inlet_lid_z", p.inlet_lid_z);
    p.outlet_x_min = t.length("outlet_x_min", p.outlet_x_min);
    p.outlet_x_max = t.length("outlet_x_max", p.outlet_x_max);
    p.outlet_bottom = t.length("outlet_bottom", p.outlet_bottom);
    p.shaft_diameter = t.length("shaft_diameter", p.shaft_diameter);
    p.disc_diameter = t.length("disc_diameter", p.disc_diameter);
    p.disc_thickness = t.length("disc_thickness", p.disc_thickness);
    p.disc_count = count(t, "disc_count", p.disc_count);
    p.end_clearance = t.length("end_clearance", p.end_clearance);
    p.pin_count = count(t, "pin_count", p.pin_count);
    p.pin_circle_diameter = t.length("pin_circle_diameter", p.pin_circle_diameter);
    p.pin_diameter = t.length("pin_diameter", p.pin_diameter);
    p.pin_phase = t.number("pin_phase_deg", p.pin_phase * 180.0 / std::numbers::pi) *
                  std::numbers::pi / 180.0;
    p.hammers_per_gap = count(t, "hammers_per_gap", p.hammers_per_gap);
    p.hammer_length = t.length("hammer_length", p.hammer_length);
    p.hammer_width = t.length("hammer_width", p.hammer_width);
    p.hammer_thickness = t.length("hammer_thickness", p.hammer_thickness);
    p.hole_diameter = t.length("hole_diameter", p.hole_diameter);
    p.hole_offset = t.length("hole_offset", p.hole_offset);
    p.density = t.number("density", p.density);
    t.finish();
    report(t, mesh::problems(p));
    return p;
}

} // namespace

const std::vector<std::string>& geometryFixtureNames()
{
    static const std::vector<std::string> names{"impact_tester", "bending", "compression",
                                                "crusher"};
    return names;
}

std::vector<mesh::FixtureSet> parseGeometryDeck(const std::string& text, const std::string& name,
                                                const std::vector<std::string>& only)
{
    toml::value doc = parseToml(text, name);
    const DeckTable root(doc, "");
    const auto& names = geometryFixtureNames();
    // A misspelt table is reported as such before anything is read.
    for (const auto& [key, value] : doc.as_table())
    {
        (void)value;
        if (key != "title" && key != "description" &&
            std::find(names.begin(), names.end(), key) == names.end())
            root.fail(key, fmt::format("unknown key (no such fixture table); expected one of: "
                                       "title, description, {}",
                                       fmt::join(names, ", ")));
    }
    root.string("title", "");
    root.string("description", "");
    std::vector<std::string> present;
    for (const auto& n : names)
        if (root.has(n))
            present.push_back(n);
    if (present.empty())
        root.fail("", fmt::format("the geometry deck lists no fixture: add one of the tables [{}]",
                                  fmt::join(names, "], [")));
    for (const auto& o : only)
        if (std::find(present.begin(), present.end(), o) == present.end())
            throw InputError(
                fmt::format("{}: --only {}: no such fixture in the deck (it lists: {})", name, o,
                            fmt::join(present, ", ")));

    // Every table is read and checked, also those that --only leaves out.
    std::vector<mesh::FixtureSet> out;
    auto wanted = [&](const std::string& n) {
        return root.has(n) &&
               (only.empty() || std::find(only.begin(), only.end(), n) != only.end());
    };
    std::optional<mesh::ImpactTesterParams> impact;
    std::optional<mesh::BendingParams> bend;
    std::optional<mesh::CompressionParams> comp;
    std::optional<mesh::CrusherParams> crush;
    if (root.has("impact_tester"))
        impact = readImpactTester(root.table("impact_tester"));
    if (root.has("bending"))
        bend = readBending(root.table("bending"));
    if (root.has("compression"))
        comp = readCompression(root.table("compression"));
    if (root.has("crusher"))
        crush = readCrusher(root.table("crusher"));
    root.finish();
    if (wanted("impact_tester"))
        out.push_back(mesh::impactTester(*impact));
    if (wanted("bending"))
        out.push_back(mesh::bending(*bend));
    if (wanted("compression"))
        out.push_back(mesh::compression(*comp));
    if (wanted("crusher"))
        out.push_back(mesh::crusher(*crush));
    return out;
}

std::vector<mesh::FixtureSet> loadGeometryDeck(const std::filesystem::path& file,
                                               const std::vector<std::string>& only)
{
    std::ifstream in(file);
    if (!in)
        throw InputError(fmt::format("{}: cannot open geometry deck file", file.string()));
    std::stringstream buf;
    buf << in.rdbuf();
    return parseGeometryDeck(buf.str(), file.string(), only);
}

} // namespace stalkdem::deck
