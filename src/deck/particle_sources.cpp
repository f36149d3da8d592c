#include "deck/particle_sources.hpp"

#include "particles/stalk_builder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <unordered_map>

namespace stalkdem::deck
{

namespace
{

struct Builder
{
    Setup& setup;
    const std::map<std::string, int>& materials;
    std::set<GlobalId> used_ids;
    GlobalId next_id = 1;

    /// Next automatic id: counts up from 1, skipping ids that [[particle]] tables took.
    GlobalId autoId()
    {
        while (used_ids.count(next_id))
            ++next_id;
        return next_id;
    }

    int material(const DeckTable& t, const std::string& key, const std::string& name) const
    {
        const auto it = materials.find(name);
        if (it == materials.end())
            t.fail(key, fmt::format("unknown material \"{}\"; define it in [[materials]]", name));
        return it->second;
    }

    int group(const DeckTable& t)
    {
        const std::string g = t.string("group", "");
        if (g.empty())
            return -1;
        auto& names = setup.group_names;
        const auto it = std::find(names.begin(), names.end(), g);
        if (it != names.end())
            return static_cast<int>(it - names.begin());
        names.push_back(g);
        return static_cast<int>(names.size() - 1);
    }

    double radius(const DeckTable& t) const
    {
        const double r = t.length("radius");
        return t.checked("radius", r, r > 0, "a radius > 0 m");
    }

    void add(const DeckTable& t, const std::string& key, GlobalId id, int mat, int grp, double r,
             const Vec3& x, const Vec3& v, const Vec3& w)
    {
        if (!used_ids.insert(id).second)
            t.fail(key, fmt::format("particle id {} is used twice", id));
        const MaterialSpec& m = setup.materials[mat];
        setup.particles.add(id, mat, r, m.density, m.youngs_modulus, m.poisson_ratio, x, v, w);
        setup.particles.group.back() = grp;
    }
};

void readSingles(const DeckTable& root, Builder& b)
{
    for (const auto& t : root.tables("particle"))
    {
        const int mat = b.material(t, "material", t.string("material"));
        const double r = b.radius(t);
        const std::int64_t id = t.integer("id", static_cast<std::int64_t>(b.autoId()));
        if (id < 1)
            t.fail("id", "expected a particle id >= 1");
        const Vec3 x = t.lengthVec3("position");
        const Vec3 v = t.vec3("velocity", Vec3::Zero());
        const Vec3 w = t.vec3("angular_velocity", Vec3::Zero());
        const int grp = b.group(t);
        t.finish();
        b.add(t, "id", static_cast<GlobalId>(id), mat, grp, r, x, v, w);
    }
}

void readLattices(const DeckTable& root, Builder& b)
{
    for (const auto& t : root.tables("lattice"))
    {
        const int mat = b.material(t, "material", t.string("material"));
        const double r = b.radius(t);
        const Vec3 origin = t.lengthVec3("origin");
        const auto counts = t.integers("counts");
        if (counts.size() != 3 || *std::min_element(counts.begin(), counts.end()) < 1)
            t.fail("counts", "expected three particle counts >= 1, e.g. [10, 4, 4]");
        const double spacing = t.length("spacing", 2.0 * r);
        t.checked("spacing", spacing, spacing > 0, "a lattice spacing > 0 m");
        const double jitter = t.length("jitter", 0.0);
        t.checked("jitter", jitter, jitter >= 0, "a jitter >= 0 m");
        const std::int64_t seed = t.integer("seed", 1);
        const Vec3 v = t.vec3("velocity", Vec3::Zero());
        const int grp = b.group(t);
        t.finish();
        // Seeded per table: the same deck gives the same particles on any machine.
        std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
        std::uniform_real_distribution<double> u(-jitter, jitter);
        for (std::int64_t k = 0; k < counts[2]; ++k)
            for (std::int64_t j = 0; j < counts[1]; ++j)
                for (std::int64_t i = 0; i < counts[0]; ++i)
                {
                    Vec3 x = origin + spacing * Vec3(double(i), double(j), double(k));
                    if (jitter > 0)
                        x += Vec3(u(rng), u(rng), u(rng));
                    b.add(t, "counts", b.autoId(), mat, grp, r, x, v, Vec3::Zero());
                }
    }
}

/// Random sequential addition of non-overlapping spheres in a box (deterministic per seed).
void readRandomBoxes(const DeckTable& root, Builder& b)
{
    for (const auto& t : root.tables("random_box"))
    {
        const int mat = b.material(t, "material", t.string("material"));
        const double r = b.radius(t);
        const Vec3 lo = t.lengthVec3("min"), hi = t.lengthVec3("max");
        if ((hi - lo).minCoeff() <= 2 * r)
            t.fail("max", "the box must be larger than one particle diameter in every direction");
        const std::int64_t count = t.integer("count");
        if (count < 1)
            t.fail("count", "expected a particle count >= 1");
        const std::int64_t seed = t.integer("seed", 1);
        const Vec3 v = t.vec3("velocity", Vec3::Zero());
        const int grp = b.group(t);
        t.finish();
        std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
        std::uniform_real_distribution<double> ux(lo.x() + r, hi.x() - r),
            uy(lo.y() + r, hi.y() - r), uz(lo.z() + r, hi.z() - r);
        const double cell = 2 * r;
        std::unordered_map<std::uint64_t, std::vector<Vec3>> grid;
        auto key = [&](long i, long j, long k)
        {
            return (static_cast<std::uint64_t>(i & 0x1FFFFF) << 42) |
                   (static_cast<std::uint64_t>(j & 0x1FFFFF) << 21) |
                   static_cast<std::uint64_t>(k & 0x1FFFFF);
        };
        std::int64_t placed = 0, attempts = 0;
        const std::int64_t max_attempts = 1000 * count;
        while (placed < count)
        {
            if (++attempts > max_attempts)
                t.fail("count", fmt::format("could place only {} of {} non-overlapping spheres; "
                                            "enlarge the box or lower the count",
                                            placed, count));
            const Vec3 x(ux(rng), uy(rng), uz(rng));
            const long ci = long(std::floor((x.x() - lo.x()) / cell)),
                       cj = long(std::floor((x.y() - lo.y()) / cell)),
                       ck = long(std::floor((x.z() - lo.z()) / cell));
            bool free = true;
            for (long di = -1; di <= 1 && free; ++di)
                for (long dj = -1; dj <= 1 && free; ++dj)
                    for (long dk = -1; dk <= 1 && free; ++dk)
                        if (auto it = grid.find(key(ci + di, cj + dj, ck + dk)); it != grid.end())
                            for (const Vec3& y : it->second)
                                if ((x - y).squaredNorm() < 4 * r * r)
                                {
                                    free = false;
                                    break;
                                }
            if (!free)
                continue;
            grid[key(ci, cj, ck)].push_back(x);
            b.add(t, "count", b.autoId(), mat, grp, r, x, v, Vec3::Zero());
            ++placed;
        }
    }
}

std::vector<std::string> splitCsv(const std::string& line)
{
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ','))
    {
        cell.erase(0, cell.find_first_not_of(" \t\r"));
        cell.erase(cell.find_last_not_of(" \t\r") + 1);
        out.push_back(cell);
    }
    return out;
}

/// CSV with a header naming the columns: x, y, z, radius (m) required; id, material, vx, vy,
/// vz, wx, wy, wz optional. Lines starting with '#' are comments.
void readParticleFiles(const DeckTable& root, Builder& b, const std::filesystem::path& base)
{
    for (const auto& t : root.tables("particle_file"))
    {
        const std::filesystem::path path = base / t.string("path");
        const std::string default_mat = t.string("material", "");
        const double scale = t.number("length_scale", 1.0);
        t.checked("length_scale", scale, scale > 0, "a length scale > 0 (e.g. 1e-3 for mm)");
        const int grp = b.group(t);
        t.finish();
        std::ifstream in(path);
        if (!in)
            t.fail("path", fmt::format("cannot open particle file {}", path.string()));
        std::string line;
        std::vector<std::string> header;
        std::map<std::string, std::size_t> col;
        std::size_t line_no = 0;
        while (std::getline(in, line))
        {
            ++line_no;
            if (line.empty() || line[0] == '#')
                continue;
            const auto cells = splitCsv(line);
            if (header.empty())
            {
                header = cells;
                for (std::size_t c = 0; c < cells.size(); ++c)
                    col[cells[c]] = c;
                for (const char* need : {"x", "y", "z", "radius"})
                    if (!col.count(need))
                        throw InputError(fmt::format("{}:{}: header lacks column '{}' (need x, y, "
                                                     "z, radius; optional id, material, vx..wz)",
                                                     path.string(), line_no, need));
                continue;
            }
            if (cells.size() != header.size())
                throw InputError(fmt::format("{}:{}: expected {} columns, found {}", path.string(),
                                             line_no, header.size(), cells.size()));
            auto num = [&](const char* name, double fallback)
            {
                const auto it = col.find(name);
                if (it == col.end())
                    return fallback;
                try
                {
                    std::size_t pos = 0;
                    const double v = std::stod(cells[it->second], &pos);
                    if (pos != cells[it->second].size())
                        throw std::invalid_argument(name);
                    return v;
                }
                catch (const std::exception&)
                {
                    throw InputError(fmt::format("{}:{}: column '{}': expected a number, got '{}'",
                                                 path.string(), line_no, name, cells[it->second]));
                }
            };
            const std::string mat_name =
                col.count("material") ? cells[col["material"]] : default_mat;
            if (mat_name.empty())
                throw InputError(fmt::format("{}:{}: no material: add a 'material' column or "
                                             "material = \"...\" in [[particle_file]]",
                                             path.string(), line_no));
            const auto mit = b.materials.find(mat_name);
            if (mit == b.materials.end())
                throw InputError(fmt::format("{}:{}: unknown material \"{}\"", path.string(),
                                             line_no, mat_name));
            const double r = num("radius", 0) * scale;
            if (!(r > 0))
                throw InputError(fmt::format("{}:{}: radius must be > 0", path.string(), line_no));
            const double idv = col.count("id") ? num("id", 0) : double(b.autoId());
            const Vec3 x = scale * Vec3(num("x", 0), num("y", 0), num("z", 0));
            const Vec3 v(num("vx", 0), num("vy", 0), num("vz", 0));
            const Vec3 w(num("wx", 0), num("wy", 0), num("wz", 0));
            if (idv < 1)
                throw InputError(fmt::format("{}:{}: id must be >= 1", path.string(), line_no));
            b.add(t, "path", static_cast<GlobalId>(idv), mit->second, grp, r, x, v, w);
        }
    }
}

/// Contact radius at bonding of material `m`: its own, else [bonding] contact_radius, else 0.
double bondingRadius(const DeckTable& root, const Setup& setup, int m)
{
    if (setup.materials[m].contact_radius > 0)
        return setup.materials[m].contact_radius;
    return root.has("bonding") ? root.table("bonding").length("contact_radius", 0.0) : 0.0;
}

/// Pairs within bonding range that straddle the plane above `layer`: the bonds that will
/// carry a load across that section. Only the layers a bond can reach are searched
/// (particles are stored layer by layer), so a whole stalk costs no quadratic start-up.
std::size_t bondsAcross(const StalkBuild& sb, int layer, const std::vector<double>& rc_of_mat,
                        double spacing)
{
    const double reach = 2 * *std::max_element(rc_of_mat.begin(), rc_of_mat.end());
    const int window = static_cast<int>(std::ceil(reach / spacing));
    const int n_layers = static_cast<int>(sb.layers.size());
    std::vector<std::size_t> start(sb.layers.size() + 1, sb.particles.size());
    for (std::size_t i = sb.particles.size(); i-- > 0;)
        start[static_cast<std::size_t>(sb.particles[i].layer)] = i;
    for (std::size_t k = sb.layers.size(); k-- > 0;) // empty layers start where the next does
        start[k] = std::min(start[k], start[k + 1]);
    auto first = [&](int k) { return start[static_cast<std::size_t>(std::clamp(k, 0, n_layers))]; };
    std::size_t n = 0;
    for (std::size_t i = first(layer - window + 1); i < first(layer + 1); ++i)
        for (std::size_t j = first(layer + 1); j < first(layer + window + 1); ++j)
        {
            const auto &p = sb.particles[i], &q = sb.particles[j];
            if ((p.local - q.local).norm() < rc_of_mat[p.material] + rc_of_mat[q.material])
                ++n;
        }
    return n;
}

StalkSpec stalkSpec(const DeckTable& t, const Builder& b)
{
    StalkSpec s;
    s.particle_radius = b.radius(t);
    s.spacing = t.length("spacing", 2 * s.particle_radius);
    s.internode_lengths = t.lengths("internode_lengths");
    s.long_diameter = t.lengths("long_diameters");
    s.short_diameter = t.lengths("short_diameters");
    s.skin_thickness = t.lengthOrLengths("skin_thickness", 0.0);
    if (s.skin_thickness.size() != 1 && s.skin_thickness.size() != s.internode_lengths.size())
        t.fail("skin_thickness",
               fmt::format("expected one thickness or an array of {} (one per internode), got {}",
                           s.internode_lengths.size(), s.skin_thickness.size()));
    s.first_upper_internode = static_cast<int>(t.integer("first_upper_internode", 6));
    s.lower_skin = b.material(t, "lower_skin", t.string("lower_skin"));
    s.upper_skin = b.material(t, "upper_skin", t.string("upper_skin"));
    s.pulp = b.material(t, "pulp", t.string("pulp"));
    if (t.has("cut") && t.has("internode"))
        t.fail("internode", "give either 'cut' = [start, end] or 'internode' + 'length', not both");
    if (t.has("cut"))
    {
        const auto cut = t.lengths("cut");
        if (cut.size() != 2)
            t.fail("cut", "expected [start, end] in metres from the root end");
        s.cut_from = cut[0];
        s.cut_to = cut[1];
    }
    else if (t.has("internode"))
    {
        const std::int64_t i = t.integer("internode");
        if (i < 1 || i > static_cast<std::int64_t>(s.internode_lengths.size()))
            t.fail("internode",
                   fmt::format("expected an internode from 1 to {}", s.internode_lengths.size()));
        double mid = 0;
        for (std::int64_t k = 0; k < i - 1; ++k)
            mid += s.internode_lengths[k];
        mid += 0.5 * s.internode_lengths[i - 1];
        const double len = t.length("length");
        t.checked("length", len, len > 0, "a specimen length > 0 m");
        s.cut_from = mid - 0.5 * len;
        s.cut_to = mid + 0.5 * len;
    }
    if (t.has("axes_scale"))
    {
        const auto f = t.numbers("axes_scale");
        if (f.size() != 2)
            t.fail("axes_scale", "expected two factors [long, short]");
        s.scale_long = f[0];
        s.scale_short = f[1];
    }
    s.rind_density = t.number("rind_density", 0.0);
    s.pith_density = t.number("pith_density", 0.0);
    s.packing = t.choice("packing", {"rings", "hex_core"}, "rings") == "hex_core"
                    ? StalkPacking::kHexCore
                    : StalkPacking::kRings;
    return s;
}

/// Orthonormal frame: columns = long axis, short axis, stalk axis.
Eigen::Matrix3d stalkFrame(const DeckTable& t)
{
    const Vec3 axis = t.vec3("axis", Vec3::UnitZ());
    const Vec3 longa = t.vec3("long_axis", Vec3::UnitX());
    if (axis.norm() == 0)
        t.fail("axis", "expected a non-zero direction along the stalk");
    const Vec3 ez = axis.normalized();
    const Vec3 ex_raw = longa - longa.dot(ez) * ez;
    if (ex_raw.norm() < 1e-6 * longa.norm() || longa.norm() == 0)
        t.fail("long_axis", "expected a direction not parallel to 'axis'");
    Eigen::Matrix3d f;
    f.col(0) = ex_raw.normalized();
    f.col(2) = ez;
    f.col(1) = ez.cross(f.col(0));
    return f;
}

std::string stalkNotes(std::size_t index, const StalkBuild& sb, const std::vector<double>& rc,
                       double spacing)
{
    std::string out = fmt::format("stalk[{}]       {} particles in {} layers", index,
                                  sb.particles.size(), sb.layers.size());
    // One line per internode in the cut: its middle layer's counts and the bonds across.
    int first = 0;
    for (std::size_t k = 1; k <= sb.layers.size(); ++k)
        if (k == sb.layers.size() || sb.layers[k].internode != sb.layers[first].internode)
        {
            const int mid = (first + static_cast<int>(k) - 1) / 2;
            const StalkLayer& l = sb.layers[mid];
            out += fmt::format(
                "\n  internode {:2}: section {:.2f} x {:.2f} mm: {} skin + {} pulp particles, "
                "{} bond candidates across it",
                l.internode, 1e3 * l.long_diameter, 1e3 * l.short_diameter, l.skin, l.pulp,
                bondsAcross(sb, mid, rc, spacing));
            first = static_cast<int>(k);
        }
    return out;
}

/// Where the stalk lies, for the effects library's bond effects (gids are given in order).
physics::StalkFrame stalkFrame(const StalkSpec& spec, const Vec3& origin, const Vec3& axis,
                               GlobalId first, GlobalId last)
{
    physics::StalkFrame f;
    f.first_gid = first;
    f.last_gid = last;
    f.origin = origin;
    f.axis = axis;
    f.cut_from = spec.cut_from;
    f.internode_lengths = spec.internode_lengths;
    f.first_upper_internode = spec.first_upper_internode;
    f.skin_materials = {spec.lower_skin, spec.upper_skin};
    return f;
}

void readStalks(const DeckTable& root, Builder& b, std::vector<std::string>& notes)
{
    std::vector<double> rc(b.setup.materials.size());
    for (std::size_t m = 0; m < rc.size(); ++m)
        rc[m] = bondingRadius(root, b.setup, static_cast<int>(m));
    std::size_t index = 0;
    for (const auto& t : root.tables("stalk"))
    {
        const StalkSpec spec = stalkSpec(t, b);
        const Vec3 origin = t.lengthVec3("origin", Vec3::Zero());
        const Eigen::Matrix3d frame = stalkFrame(t);
        const Vec3 v = t.vec3("velocity", Vec3::Zero());
        const int grp = b.group(t);
        t.finish();
        StalkBuild sb;
        try
        {
            sb = buildStalk(spec);
        }
        catch (const std::invalid_argument& e)
        {
            t.fail("", e.what());
        }
        ParticleStore& ps = b.setup.particles;
        const std::size_t first = ps.size();
        for (const auto& p : sb.particles)
        {
            b.add(t, "internode_lengths", b.autoId(), p.material, grp, spec.particle_radius,
                  origin + frame * p.local, v, Vec3::Zero());
            if (p.mass > 0)
            {
                ps.mass.back() = p.mass;
                ps.inertia.back() = 0.4 * p.mass * spec.particle_radius * spec.particle_radius;
            }
        }
        if (ps.size() > first)
            b.setup.effects.stalks.push_back(
                stalkFrame(spec, origin, frame.col(2), ps.gid[first], ps.gid.back()));
        notes.push_back(stalkNotes(index++, sb, rc, spec.spacing));
    }
}

} // namespace

void readParticleSources(const DeckTable& root, Setup& setup,
                         const std::map<std::string, int>& material_index,
                         const std::filesystem::path& base_dir, std::vector<std::string>& notes)
{
    Builder b{setup, material_index, {}, 1};
    readSingles(root, b);
    readLattices(root, b);
    readRandomBoxes(root, b);
    readParticleFiles(root, b, base_dir);
    readStalks(root, b, notes);
}

void readMotion(const DeckTable& root, Setup& setup)
{
    ParticleStore& p = setup.particles;
    for (const auto& t : root.tables("motion"))
    {
        std::vector<std::size_t> sel;
        const bool by_group = t.has("group"), by_ids = t.has("ids"),
                   by_region = t.has("region_min");
        if (int(by_group) + int(by_ids) + int(by_region) != 1)
            t.fail("", "select particles with exactly one of 'group', 'ids' or "
                       "'region_min'/'region_max'");
        if (by_group)
        {
            const std::string g = t.string("group");
            const auto& names = setup.group_names;
            const auto it = std::find(names.begin(), names.end(), g);
            if (it == names.end())
                t.fail("group", fmt::format("no particle belongs to group \"{}\"", g));
            for (std::size_t i = 0; i < p.size(); ++i)
                if (p.group[i] == it - names.begin())
                    sel.push_back(i);
        }
        else if (by_ids)
        {
            for (auto id : t.integers("ids"))
            {
                const auto it = std::find(p.gid.begin(), p.gid.end(), static_cast<GlobalId>(id));
                if (it == p.gid.end())
                    t.fail("ids", fmt::format("no particle has id {}", id));
                sel.push_back(static_cast<std::size_t>(it - p.gid.begin()));
            }
        }
        else
        {
            const Vec3 lo = t.lengthVec3("region_min"), hi = t.lengthVec3("region_max");
            for (std::size_t i = 0; i < p.size(); ++i)
                if ((p.position[i].array() >= lo.array()).all() &&
                    (p.position[i].array() <= hi.array()).all())
                    sel.push_back(i);
            if (sel.empty())
                t.fail("region_min", "the region contains no particle");
        }
        std::vector<std::string> fix;
        if (t.has("fix"))
            fix = t.strings("fix");
        for (const auto& f : fix)
            if (f != "translation" && f != "rotation")
                t.fail("fix",
                       fmt::format("expected \"translation\" and/or \"rotation\", got \"{}\"", f));
        const bool has_v = t.has("velocity"), has_w = t.has("angular_velocity");
        const Vec3 v = t.vec3("velocity", Vec3::Zero());
        const Vec3 w = t.vec3("angular_velocity", Vec3::Zero());
        const Vec3 f0 = t.vec3("force", Vec3::Zero());
        const Vec3 frate = t.vec3("force_rate", Vec3::Zero());
        t.finish();
        const bool fix_t = has_v || std::count(fix.begin(), fix.end(), "translation");
        const bool fix_r = has_w || std::count(fix.begin(), fix.end(), "rotation");
        for (std::size_t i : sel)
        {
            if (fix_t)
            {
                p.motion[i] |= kPrescribedTranslation;
                p.prescribed_velocity[i] = v;
                p.velocity[i] = v;
            }
            if (fix_r)
            {
                p.motion[i] |= kPrescribedRotation;
                p.prescribed_omega[i] = w;
                p.angular_velocity[i] = w;
            }
            p.external_force[i] += f0;
            p.external_force_rate[i] += frate;
        }
    }
}

} // namespace stalkdem::deck
