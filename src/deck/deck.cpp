#include "deck/deck.hpp"

#include "core/registry.hpp"
#include "deck/body_deck.hpp"
#include "deck/deck_table.hpp"
#include "deck/effects_deck.hpp"
#include "deck/particle_sources.hpp"
#include "deck/zone_deck.hpp"

#include <fmt/format.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace stalkdem::deck
{

namespace
{

/// Parses one TOML value written on the command line; a bare word becomes a string.
toml::value parseOverrideValue(const std::string& text, const std::string& origin)
{
    std::istringstream in("v = " + text);
    try
    {
        return toml::find(toml::parse(in, origin), "v");
    }
    catch (const std::exception&)
    {
    }
    try
    {
        std::istringstream quoted("v = \"" + text + "\"");
        return toml::find(toml::parse(quoted, origin), "v");
    }
    catch (const std::exception&)
    {
        // e.g. a stray quote: neither a TOML value nor a bare word. An input error (exit 2).
        throw InputError(fmt::format("{}: expected a TOML value after '=' (a number, true/false, "
                                     "\"text\", [a, b, c]) or a bare word",
                                     origin));
    }
}

/// Applies "a.b.c=VALUE" (numeric segments index arrays) to the parsed deck.
void applyOverride(toml::value& root, const std::string& assignment)
{
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw InputError(
            fmt::format("--set '{}': expected KEY=VALUE with a dotted KEY", assignment));
    const std::string key = assignment.substr(0, eq);
    toml::value* node = &root;
    std::string walked;
    std::size_t start = 0;
    for (;;)
    {
        const auto dot = key.find('.', start);
        const std::string seg = key.substr(start, dot == std::string::npos ? dot : dot - start);
        walked += (walked.empty() ? "" : ".") + seg;
        const bool last = dot == std::string::npos;
        if (node->is_array())
        {
            std::size_t idx = 0;
            try
            {
                idx = std::stoul(seg);
            }
            catch (const std::exception&)
            {
                throw InputError(fmt::format("--set '{}': '{}' is an array; expected an index",
                                             assignment, walked));
            }
            if (idx >= node->as_array().size())
                throw InputError(fmt::format("--set '{}': index {} out of range (size {})",
                                             assignment, idx, node->as_array().size()));
            node = &node->as_array()[idx];
        }
        else if (node->is_table())
        {
            auto& tab = node->as_table();
            // A table created here carries the --set text as its location, so an unknown
            // key in it is reported at "--set ...", not at "unknown file".
            if (!last && !tab.count(seg))
                tab[seg] = parseOverrideValue("{}", "--set " + assignment);
            node = &tab[seg];
        }
        else
            throw InputError(fmt::format("--set '{}': '{}' is not a table", assignment, walked));
        if (last)
            break;
        start = dot + 1;
    }
    *node = parseOverrideValue(assignment.substr(eq + 1), "--set " + assignment);
}

struct Context
{
    std::map<std::string, int> material_index;
    std::vector<double> density;
};

int materialIndex(const DeckTable& t, const std::string& key, const std::string& name,
                  const Context& ctx)
{
    const auto it = ctx.material_index.find(name);
    if (it == ctx.material_index.end())
        t.fail(key, fmt::format("unknown material \"{}\"; define it in [[materials]]", name));
    return it->second;
}

std::pair<int, int> materialPair(const DeckTable& t, const Context& ctx)
{
    const auto names = t.strings("materials");
    if (names.size() != 2)
        t.fail("materials", "expected two material names");
    return {materialIndex(t, "materials", names[0], ctx),
            materialIndex(t, "materials", names[1], ctx)};
}

void readMaterials(const DeckTable& root, Deck& d, Context& ctx)
{
    auto mats = root.tables("materials");
    if (mats.empty())
        root.fail("materials", "at least one [[materials]] table is required");
    for (const auto& m : mats)
    {
        const std::string name = m.string("name");
        if (ctx.material_index.count(name))
            m.fail("name", fmt::format("material \"{}\" is defined twice", name));
        MaterialSpec spec;
        spec.name = name;
        const double E = m.number("youngs_modulus");
        spec.youngs_modulus = m.checked("youngs_modulus", E, E > 0, "a Young's modulus > 0 Pa");
        const double nu = m.number("poisson_ratio");
        spec.poisson_ratio =
            m.checked("poisson_ratio", nu, nu > -1.0 && nu < 0.5, "a Poisson ratio in (-1, 0.5)");
        const double rho = m.number("density");
        spec.density = m.checked("density", rho, rho > 0, "a density > 0 kg/m^3");
        spec.contact_radius = m.length("contact_radius", 0.0);
        m.checked("contact_radius", spec.contact_radius, spec.contact_radius >= 0,
                  "a contact radius > 0 m");
        spec.contact_radius_after = m.length("contact_radius_after", 0.0);
        m.checked("contact_radius_after", spec.contact_radius_after, spec.contact_radius_after >= 0,
                  "a contact radius > 0 m");
        m.string("source", "");
        m.finish();
        ctx.material_index[name] = static_cast<int>(d.setup.material_names.size());
        ctx.density.push_back(spec.density);
        d.setup.material_names.push_back(name);
        d.setup.materials.push_back(spec);
    }
}

void readInteractions(const DeckTable& root, Deck& d, const Context& ctx)
{
    d.setup.interactions = PairTable<Interaction>(d.setup.material_names.size());
    for (const auto& t : root.tables("interactions"))
    {
        const auto [a, b] = materialPair(t, ctx);
        Interaction it;
        const double e = t.number("restitution");
        it.restitution = t.checked("restitution", e, e > 0.0 && e <= 1.0,
                                   "a coefficient of restitution in (0, 1]");
        const double mu = t.number("friction");
        it.friction = t.checked("friction", mu, mu >= 0.0, "a friction coefficient >= 0");
        const double mur = t.number("rolling_friction", 0.0);
        it.rolling_friction =
            t.checked("rolling_friction", mur, mur >= 0.0, "a rolling friction coefficient >= 0");
        if (t.has("effective_youngs_modulus") != t.has("effective_shear_modulus"))
            t.fail(
                t.has("effective_youngs_modulus") ? "effective_shear_modulus"
                                                  : "effective_youngs_modulus",
                "give both effective_youngs_modulus and effective_shear_modulus (Pa), or neither");
        if (t.has("effective_youngs_modulus"))
        {
            const double ey = t.number("effective_youngs_modulus");
            it.eff_youngs =
                t.checked("effective_youngs_modulus", ey, ey > 0, "a modulus E* > 0 Pa");
            const double es = t.number("effective_shear_modulus");
            it.eff_shear = t.checked("effective_shear_modulus", es, es > 0, "a modulus G* > 0 Pa");
        }
        t.string("source", "");
        t.finish();
        if (d.setup.interactions.get(a, b))
            t.fail("materials", "this material pair already has an [[interactions]] entry");
        d.setup.interactions.set(a, b, it);
    }
}

/// Contact radii only matter for particles whose material can bond; the rest keep their
/// physical radius. A material may override the [bonding] values (EDEM sets them per type).
void assignContactRadii(const DeckTable& t, Deck& d, double rc, double rc_after)
{
    const auto& bs = d.setup.bonding;
    const std::size_t nm = d.setup.material_names.size();
    std::vector<bool> bonds(nm, false);
    for (std::size_t a = 0; a < nm; ++a)
        for (std::size_t b = 0; b < nm; ++b)
            if (bs.params.get(a, b))
                bonds[a] = true;
    ParticleStore& p = d.setup.particles;
    for (std::size_t i = 0; i < p.size(); ++i)
    {
        const MaterialSpec& m = d.setup.materials[p.material[i]];
        if (!bonds[p.material[i]])
            continue;
        const double r_bond = m.contact_radius > 0 ? m.contact_radius : rc;
        const double r_after = m.contact_radius_after > 0 ? m.contact_radius_after : rc_after;
        if (r_bond < p.radius[i] || r_after < p.radius[i])
            t.fail("contact_radius",
                   fmt::format("contact radius ({} m at bonding, {} m after) is smaller than the "
                               "radius {} m of particle {} (material \"{}\"); it must not be",
                               r_bond, r_after, p.radius[i], p.gid[i], m.name));
        p.contact_radius_bonding[i] = r_bond;
        p.contact_radius_after[i] = r_after;
    }
}

void readBonding(const DeckTable& root, Deck& d, const Context& ctx)
{
    BondingSetup& bs = d.setup.bonding;
    bs.params = PairTable<physics::BondParams>(d.setup.material_names.size());
    const auto rows = root.tables("bonds");
    if (!root.has("bonding"))
    {
        if (!rows.empty())
            root.fail("bonds", "[[bonds]] needs a [bonding] table (formation time, contact radii)");
        return;
    }
    // The bond model is read again (and checked) with the rest of [simulation].
    const std::string bond_model =
        root.has("simulation") ? root.table("simulation").string("bond_model", "parallel_bond")
                               : "parallel_bond";
    const DeckTable t = root.table("bonding");
    bs.enabled = t.boolean("enabled", true);
    const double time = t.number("time", 0.0);
    bs.time = t.checked("time", time, time >= 0, "a bond formation time >= 0 s");
    const double rc = t.length("contact_radius");
    t.checked("contact_radius", rc, rc > 0, "a contact radius > 0");
    const double rc_after = t.length("contact_radius_after", rc);
    t.checked("contact_radius_after", rc_after, rc_after > 0, "a contact radius > 0");
    const std::string breakage = t.choice("breakage", {"signed", "magnitude"}, "signed");
    bs.switches.breakage = breakage == "signed" ? physics::BreakageStress::kSigned
                                                : physics::BreakageStress::kMagnitude;
    bs.switches.rotate_with_pair = t.boolean("rotate_with_pair", true);
    bs.switches.moments_on_particles = t.boolean("moments_on_particles", true);
    bs.switches.softening =
        t.choice("softening", {"exponential", "linear"}, "exponential") == "linear"
            ? physics::SofteningLaw::kLinear
            : physics::SofteningLaw::kExponential;
    t.finish();
    for (const auto& r : rows)
    {
        const auto [a, b] = materialPair(r, ctx);
        physics::BondParams p;
        auto positive = [&](const char* key, double v, const char* what)
        { return r.checked(key, v, v > 0, what); };
        p.normal_stiffness = positive("normal_stiffness", r.number("normal_stiffness"),
                                      "a normal stiffness per unit area > 0 N/m^3");
        p.shear_stiffness = positive("shear_stiffness", r.number("shear_stiffness"),
                                     "a shear stiffness per unit area > 0 N/m^3");
        p.sigma_crit = positive("critical_normal_stress", r.number("critical_normal_stress"),
                                "a critical normal stress > 0 Pa");
        p.tau_crit = positive("critical_shear_stress", r.number("critical_shear_stress"),
                              "a critical shear stress > 0 Pa");
        p.disk_radius =
            positive("disk_radius", r.length("disk_radius"), "a bonded-disk radius > 0 m");
        const double gf = r.number("fracture_energy", 0.0);
        p.fracture_energy =
            r.checked("fracture_energy", gf, gf >= 0, "a fracture energy per bond area >= 0 J/m^2");
        if (p.fracture_energy > 0 && bond_model != "softening_bond")
            r.fail("fracture_energy", "only the softening_bond model uses a fracture energy; "
                                      "set [simulation] bond_model = \"softening_bond\"");
        r.string("source", "");
        r.finish();
        if (bs.params.get(a, b))
            r.fail("materials", "this material pair already has a [[bonds]] entry");
        bs.params.set(a, b, p);
    }
    assignContactRadii(t, d, rc, rc_after);
}

void readWalls(const DeckTable& root, Deck& d, const Context& ctx)
{
    for (const auto& t : root.tables("walls"))
    {
        PlaneWall w;
        w.name = t.string("name", fmt::format("wall{}", d.setup.walls.size()));
        t.choice("type", {"plane"}, "plane");
        w.point = t.lengthVec3("point");
        const Vec3 n = t.vec3("normal");
        if (n.norm() == 0.0)
            t.fail("normal", "expected a non-zero normal vector");
        w.normal = n.normalized();
        w.velocity = t.vec3("velocity", Vec3::Zero());
        w.material = materialIndex(t, "material", t.string("material"), ctx);
        w.youngs_modulus = d.setup.materials[w.material].youngs_modulus;
        w.poisson_ratio = d.setup.materials[w.material].poisson_ratio;
        t.finish();
        d.setup.walls.push_back(w);
    }
}

void readSimulation(const DeckTable& root, Deck& d)
{
    const DeckTable t = root.table("simulation");
    const double dt = t.number("dt");
    d.setup.dt = t.checked("dt", dt, dt > 0, "a time step > 0 s");
    d.run.dt_location = t.location("dt");
    const bool has_steps = t.has("steps"), has_duration = t.has("duration");
    if (has_steps == has_duration)
        t.fail(has_steps ? "steps" : "", "give exactly one of 'steps' or 'duration' (s)");
    if (has_steps)
    {
        const auto s = t.integer("steps");
        if (s < 0)
            t.fail("steps", "expected a number of steps >= 0");
        d.run.steps = s;
    }
    else
    {
        const double dur = t.number("duration");
        t.checked("duration", dur, dur >= 0, "a duration >= 0 s");
        d.run.steps = static_cast<std::int64_t>(std::llround(dur / dt));
    }
    d.setup.gravity = t.vec3("gravity", Vec3::Zero());
    double rmin = INFINITY;
    for (double r : d.setup.particles.radius)
        rmin = std::min(rmin, r);
    const double skin = t.length("skin", std::isfinite(rmin) ? 0.5 * rmin : 1e-3);
    d.setup.skin = t.checked("skin", skin, skin > 0, "a Verlet skin > 0 m");
    const double frac = t.number("max_dt_fraction", 0.4);
    d.run.max_dt_fraction =
        t.checked("max_dt_fraction", frac, frac > 0 && frac <= 1.0, "a fraction in (0, 1]");
    d.run.allow_unsafe_dt = t.boolean("allow_unsafe_dt", false);
    const double alpha = t.number("local_damping", 0.0);
    d.setup.local_damping =
        t.checked("local_damping", alpha, alpha >= 0 && alpha < 1, "a local damping in [0, 1)");
    const std::string cm = t.string("contact_model", "hertz_mindlin");
    const auto contact = makeByName<physics::ContactModel>(cm);
    if (!contact)
        t.fail("contact_model", fmt::format("unknown contact model; known: {}",
                                            fmt::join(namesOf<physics::ContactModel>(), ", ")));
    d.setup.contact_model = *contact;
    const std::string bm = t.string("bond_model", "parallel_bond");
    const auto bond = makeByName<physics::BondModel>(bm);
    if (!bond)
        t.fail("bond_model", fmt::format("unknown bond model; known: {}",
                                         fmt::join(namesOf<physics::BondModel>(), ", ")));
    d.setup.bond_model = *bond;
    t.finish();
}

void readOutput(const DeckTable& root, Deck& d)
{
    const double duration = static_cast<double>(d.run.steps) * d.setup.dt;
    if (!root.has("output"))
    {
        // Same defaults as an [output] table without these keys (runs/README.md).
        d.output.snapshot_interval = duration / 20.0;
        d.output.timeseries_interval = duration / 1000.0;
        return;
    }
    const DeckTable t = root.table("output");
    auto interval = [&](const char* key, double fallback)
    {
        const double v = t.number(key, fallback);
        return t.checked(key, v, v >= 0, "an interval >= 0 s");
    };
    d.output.snapshot_interval = interval("snapshot_interval", duration / 20.0);
    d.output.timeseries_interval = interval("timeseries_interval", duration / 1000.0);
    d.output.progress_interval = interval("progress_interval", 5.0);
    d.output.snapshots = t.boolean("snapshots", true);
    const auto every = t.integer("checkpoint_steps", 0);
    if (every < 0)
        t.fail("checkpoint_steps", "expected a number of steps >= 0 (0: no step interval)");
    d.output.checkpoint_steps = every;
    d.output.checkpoint_wall_interval = interval("checkpoint_wall_interval", 1800.0);
    d.output.checkpoint_at_end = t.boolean("checkpoint_at_end", true);
    t.finish();
}

void readParallel(const DeckTable& root, Deck& d)
{
    if (!root.has("parallel"))
        return;
    const DeckTable t = root.table("parallel");
    const double th = t.number("rebalance_threshold", d.parallel.rebalance_threshold);
    d.parallel.rebalance_threshold =
        t.checked("rebalance_threshold", th, th >= 1.0, "a ratio of max to mean work >= 1");
    const auto every = t.integer("rebalance_interval", d.parallel.rebalance_interval);
    if (every < 1)
        t.fail("rebalance_interval", "expected a number of steps >= 1");
    d.parallel.rebalance_interval = every;
    const double payback = t.number("rebalance_payback", d.parallel.rebalance_payback);
    d.parallel.rebalance_payback = t.checked("rebalance_payback", payback, payback >= 0,
                                             "a ratio of lost to repartition time >= 0");
    const double cell = t.length("cell_size", 0.0);
    d.parallel.cell_size = t.checked("cell_size", cell, cell >= 0, "a length >= 0");
    t.finish();
}

std::optional<GlobalId> findId(const ParticleStore& p, std::int64_t id)
{
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.gid[i] == static_cast<GlobalId>(id))
            return p.gid[i];
    return std::nullopt;
}

void readStop(const DeckTable& root, Deck& d)
{
    if (!root.has("stop"))
        return;
    const DeckTable t = root.table("stop");
    StopSpec& st = d.stop;
    st.enabled = true;
    st.location = t.location("");
    if (t.has("plane") == t.has("body"))
        t.fail("", "give either 'body' (stop when its load has fallen) or 'plane' (stop after a "
                   "[[planes]] monitor's first crossing)");
    if (t.has("plane"))
    {
        st.plane = t.string("plane");
        const auto& m = d.setup.monitors;
        if (std::none_of(m.begin(), m.end(), [&](const auto& x) { return x.name == st.plane; }))
            t.fail("plane", fmt::format("no [[planes]] entry is named \"{}\"", st.plane));
        const double delay = t.number("delay", 0.0);
        st.delay = t.checked("delay", delay, delay >= 0, "a time >= 0 s");
        t.finish();
        return;
    }
    st.body = t.string("body");
    const auto& bodies = d.setup.bodies;
    if (std::none_of(bodies.begin(), bodies.end(),
                     [&](const auto& b) { return b.name == st.body; }))
        t.fail("body", fmt::format("no [[bodies]] entry is named \"{}\"", st.body));
    const Vec3 dir = t.vec3("direction", Vec3::UnitZ());
    if (dir.norm() == 0)
        t.fail("direction", "expected a non-zero direction");
    st.direction = dir.normalized();
    const double peak = t.number("min_peak");
    st.min_peak = t.checked("min_peak", peak, peak > 0, "a load > 0 N that arms the rule");
    if (t.has("first_fracture_drop"))
    {
        if (t.has("fraction"))
            t.fail("fraction", "give either 'fraction' (stop once the load stays below that "
                               "fraction of its peak) or 'first_fracture_drop' (stop after the "
                               "first fracture), not both");
        const double drop = t.number("first_fracture_drop");
        st.first_fracture_drop =
            t.checked("first_fracture_drop", drop, drop > 0 && drop < 1,
                      "a fraction in (0, 1): how far the load falls below its running maximum "
                      "at a fracture");
    }
    const double f = t.number("fraction", 0.5);
    st.fraction = t.checked("fraction", f, f >= 0 && f < 1, "a fraction of the peak in [0, 1)");
    const double hold = t.number("hold_time", 0.0);
    st.hold_time = t.checked("hold_time", hold, hold >= 0, "a time >= 0 s");
    t.finish();
}

void readProbes(const DeckTable& root, Deck& d)
{
    for (const auto& t : root.tables("probes"))
    {
        ProbeSpec pr;
        pr.name = t.string("name");
        for (const auto& other : d.probes)
            if (other.name == pr.name)
                t.fail("name", "another probe has this name");
        if (pr.name.find_first_not_of(
                "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") !=
            std::string::npos)
            t.fail("name", "expected letters, digits, '_' or '-' (it names a file)");
        const std::string type =
            t.choice("type", {"particle", "pair", "bond", "group"}, "particle");
        pr.type = type == "particle" ? ProbeType::kParticle
                  : type == "pair"   ? ProbeType::kPair
                  : type == "bond"   ? ProbeType::kBond
                                     : ProbeType::kGroup;
        if (pr.type == ProbeType::kGroup)
        {
            const std::string g = t.string("group");
            const auto& names = d.setup.group_names;
            const auto it = std::find(names.begin(), names.end(), g);
            if (it == names.end())
                t.fail("group", fmt::format("no particle belongs to group \"{}\"", g));
            pr.group = static_cast<int>(it - names.begin());
        }
        else
        {
            for (auto id : t.integers("ids"))
            {
                if (!findId(d.setup.particles, id))
                    t.fail("ids", fmt::format("no particle has id {}", id));
                pr.ids.push_back(static_cast<GlobalId>(id));
            }
            const bool two = pr.type != ProbeType::kParticle;
            if ((two && pr.ids.size() != 2) || pr.ids.empty())
                t.fail("ids", two ? "expected exactly two particle ids" : "expected particle ids");
            if (two && pr.ids[0] == pr.ids[1])
                t.fail("ids", "expected two different particle ids");
        }
        const double iv = t.number("interval", d.output.timeseries_interval);
        pr.interval = t.checked("interval", iv, iv >= 0, "an interval >= 0 s");
        t.finish();
        d.probes.push_back(pr);
    }
}

/// Every pair of materials that can touch (particles with particles and walls) needs an
/// interaction row; a silent default would hide a typo.
void checkInteractionsComplete(const DeckTable& root, const Deck& d)
{
    std::vector<bool> used(d.setup.material_names.size(), false);
    for (int m : d.setup.particles.material)
        used[m] = true;
    std::vector<bool> touches = used;
    for (const auto& w : d.setup.walls)
        touches[w.material] = true;
    for (const auto& b : d.setup.bodies)
        touches[b.material] = true;
    for (std::size_t a = 0; a < used.size(); ++a)
        for (std::size_t b = 0; b < used.size(); ++b)
            if (used[a] && touches[b] && !d.setup.interactions.get(a, b))
                root.fail("interactions",
                          fmt::format("no [[interactions]] entry for materials [\"{}\", \"{}\"]",
                                      d.setup.material_names[a], d.setup.material_names[b]));
}

/// A misspelt table name ("[simulaton]") must be reported as such, not as the correct table
/// being missing, so the top level is checked before anything is read.
void rejectUnknownTopLevel(const DeckTable& root, const toml::value& doc)
{
    static const std::set<std::string> known = {
        "title",   "description", "simulation", "output",  "materials",  "interactions",
        "bonding", "bonds",       "particle",   "lattice", "random_box", "particle_file",
        "stalk",   "motion",      "walls",      "probes",  "bodies",     "parallel",
        "stop",    "feed",        "outflow",    "planes",  "effects"};
    for (const auto& [key, value] : doc.as_table())
        if (!known.count(key))
            root.fail(key, fmt::format("unknown key (no such top-level table); expected one of: {}",
                                       fmt::join(known, ", ")));
}

Deck build(const toml::value& doc, const std::string& name, const std::filesystem::path& base)
{
    Deck d;
    d.file = name;
    Context ctx;
    const DeckTable root(doc, "");
    rejectUnknownTopLevel(root, doc);
    root.string("title", "");
    root.string("description", "");
    readMaterials(root, d, ctx);
    readInteractions(root, d, ctx);
    readParticleSources(root, d.setup, ctx.material_index, base, d.notes);
    if (d.setup.particles.size() == 0)
        root.fail("", "the deck creates no particles: add [[particle]], [[lattice]], "
                      "[[random_box]], [[particle_file]] or [[stalk]] tables");
    readBonding(root, d, ctx);
    readEffects(root, d.setup, d.notes);
    readWalls(root, d, ctx);
    readMotion(root, d.setup);
    readZones(root, d.setup);
    readSimulation(root, d);
    readBodies(root, d.setup, ctx.material_index, base);
    readOutput(root, d);
    readParallel(root, d);
    readStop(root, d);
    readProbes(root, d);
    checkInteractionsComplete(root, d);
    root.finish();
    return d;
}

} // namespace

Deck parseDeck(const std::string& text, const std::string& name,
               const std::vector<std::string>& overrides, const std::filesystem::path& base_dir)
{
    toml::value doc = parseToml(text, name);
    for (const auto& o : overrides)
        applyOverride(doc, o);
    return build(doc, name, base_dir);
}

Deck loadDeck(const std::filesystem::path& file, const std::vector<std::string>& overrides)
{
    std::ifstream in(file);
    if (!in)
        throw InputError(fmt::format("{}: cannot open deck file", file.string()));
    std::stringstream buf;
    buf << in.rdbuf();
    return parseDeck(buf.str(), file.string(), overrides, file.parent_path());
}

} // namespace stalkdem::deck
