#include "particles/stalk_builder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <span>
#include <stdexcept>

namespace stalkdem
{

namespace
{

/// Samples of the arc-length table; 1440 keeps the spacing error far below 1e-4 of a step.
constexpr int kArcSamples = 1440;

using Point = Eigen::Vector2d;

/// Cumulative arc length of x = a cos t, y = b sin t at t_k = 2 pi k / kArcSamples.
std::vector<double> arcTable(double a, double b)
{
    std::vector<double> s(kArcSamples + 1, 0.0);
    const double dt = 2 * std::numbers::pi / kArcSamples;
    for (int k = 1; k <= kArcSamples; ++k)
    {
        const Point p0(a * std::cos((k - 1) * dt), b * std::sin((k - 1) * dt));
        const Point p1(a * std::cos(k * dt), b * std::sin(k * dt));
        s[k] = s[k - 1] + (p1 - p0).norm();
    }
    return s;
}

/// `n` points at equal arc length, the first at arc length phase * step from the +x vertex.
std::vector<Point> ringPoints(double a, double b, int n, double phase = 0.0)
{
    const std::vector<double> s = arcTable(a, b);
    const double step = s.back() / n, dt = 2 * std::numbers::pi / kArcSamples;
    std::vector<Point> out;
    for (int i = 0; i < n; ++i)
    {
        const double target = std::fmod((i + phase) * step, s.back());
        const auto it = std::upper_bound(s.begin(), s.end(), target);
        const auto k = static_cast<int>(std::clamp<std::ptrdiff_t>(it - s.begin(), 1, kArcSamples));
        const double f = (target - s[k - 1]) / std::max(s[k] - s[k - 1], 1e-300);
        const double t = (k - 1 + f) * dt;
        out.emplace_back(a * std::cos(t), b * std::sin(t));
    }
    return out;
}

/// Most particles of diameter `d` that fit on the ring without touching their neighbours.
int ringCount(double a, double b, double d)
{
    int n = static_cast<int>(std::floor(arcTable(a, b).back() / d));
    for (; n >= 3; --n)
    {
        const auto p = ringPoints(a, b, n, 0.0);
        double closest = (p.front() - p.back()).norm();
        for (std::size_t i = 1; i < p.size(); ++i)
            closest = std::min(closest, (p[i] - p[i - 1]).norm());
        if (closest >= d * (1 - 1e-9))
            return n;
    }
    return 0;
}

struct SectionPoint
{
    Point p;
    int ring;
};

/// True when a particle of diameter `d` at `p` would touch one of `pts`.
bool touchesAny(std::span<const SectionPoint> pts, const Point& p, double d)
{
    return std::any_of(pts.begin(), pts.end(),
                       [&](const SectionPoint& k) { return (k.p - p).norm() < d * (1 - 1e-9); });
}

/// Appends rings m = 0, 1, ... of the section shrunk by r + m d, as long as one of at least
/// three particles fits and `wanted(m)`; returns the first m not built.
template <class Wanted>
int appendRings(double a, double b, double r, double d, Wanted wanted,
                std::vector<SectionPoint>& out)
{
    int m = 0;
    for (; wanted(m); ++m)
    {
        const double am = a - r - m * d, bm = b - r - m * d;
        const int n = bm >= 0.5 * d ? ringCount(am, bm, d) : 0;
        if (n < 3)
            break;
        for (const Point& p : ringPoints(am, bm, n))
            out.push_back({p, m});
    }
    return m;
}

/// One cross-section: rings of the section shrunk by one spacing each, then a line of
/// particles along the long axis where the next ring would be too narrow.
std::vector<SectionPoint> section(double a, double b, double r, double d)
{
    std::vector<SectionPoint> out;
    const int m = appendRings(
        a, b, r, d, [](int) { return true; }, out);
    const double am = a - r - m * d, bm = b - r - m * d;
    // The tolerance keeps a line whose semi-axis is zero up to rounding.
    if (!(bm >= -1e-9 * d))
        return out;
    // The outermost particles are skin even when the section is too thin for a ring.
    const int ring = m == 0 ? 0 : -1;
    const int count = static_cast<int>(std::floor(2 * am / d)) + 1;
    std::vector<SectionPoint> line;
    for (int i = 0; i < count; ++i)
        line.push_back({Point(count > 1 ? -am + i * 2 * am / (count - 1) : 0.0, 0.0), ring});
    // An even line has no centre point; when every point of it touches the ring outside
    // (dropOverlaps() would remove them all), one particle at the centre may still fit, and
    // leaving the core empty would make a hollow, unbraced tube of what is a filled section
    // (compression, internode 2).
    const auto fits = [&](const SectionPoint& q) { return !touchesAny(out, q.p, d); };
    if (std::none_of(line.begin(), line.end(), fits) && m > 0 &&
        fits(SectionPoint{Point(0.0, 0.0), ring}))
        line = {SectionPoint{Point(0.0, 0.0), ring}};
    out.insert(out.end(), line.begin(), line.end());
    return out;
}

/// The skin rings (ring 0, and each further ring that lies within the skin `thickness`), then
/// a triangular lattice of pitch `d` inside the ring-0 path wherever it touches no ring
/// point. `layer` picks the lattice's offset: 0, 1/3 and 2/3 of (e1 + e2), the A, B and C
/// positions of a close packing, so that three successive layers sample the section at
/// three different phases and their mean pulp count varies with the area, not in steps.
std::vector<SectionPoint> hexSection(double a, double b, double r, double d, double thickness,
                                     int layer)
{
    std::vector<SectionPoint> out;
    const int m = appendRings(
        a, b, r, d, [&](int ring) { return ring == 0 || ring * d < thickness; }, out);
    const double ai = a - r, bi = b - r;
    if (!(bi > 0))
        return out;
    const Point e1(d, 0.0), e2(0.5 * d, 0.5 * std::sqrt(3.0) * d);
    const Point offset = (e1 + e2) * ((layer % 3) / 3.0);
    const int nj = static_cast<int>(std::ceil(bi / e2.y())) + 1;
    const std::span<const SectionPoint> rings(out.data(), out.size());
    std::vector<SectionPoint> lattice; // ...points a spacing apart, so only the rings can touch
    for (int j = -nj; j <= nj; ++j)
    {
        const int ni = static_cast<int>(std::ceil((ai + std::abs(j) * 0.5 * d) / d)) + 1;
        for (int i = -ni; i <= ni; ++i)
        {
            const Point p = offset + i * e1 + j * e2;
            if (std::pow(p.x() / ai, 2) + std::pow(p.y() / bi, 2) >= 1.0)
                continue;
            if (!touchesAny(rings, p, d))
                lattice.push_back({p, m});
        }
    }
    out.insert(out.end(), lattice.begin(), lattice.end());
    return out;
}

/// One layer's section in the spec's packing.
std::vector<SectionPoint> layerSection(const StalkSpec& spec, double a, double b, int internode,
                                       int layer)
{
    const double r = spec.particle_radius, d = spec.spacing;
    if (spec.packing == StalkPacking::kHexCore)
        return hexSection(a, b, r, d, stalkSkinThickness(spec, internode), layer);
    return section(a, b, r, d);
}

/// Drops any inner particle that would touch one further out (ring offsets of an ellipse are
/// not exact parallel curves, so a rare inner point can come closer than one diameter).
void dropOverlaps(std::vector<SectionPoint>& pts, double d)
{
    std::vector<SectionPoint> kept;
    for (const auto& q : pts)
        if (!touchesAny(kept, q.p, d))
            kept.push_back(q);
    pts.swap(kept);
}

/// Skin: the outer ring, and a ring further in while it lies within the skin thickness. The
/// kHexCore lattice carries the index of the first ring not built, so it is pulp unless the
/// section is too small for that ring and still inside the skin thickness.
bool isSkin(const StalkSpec& spec, const SectionPoint& q, double thickness)
{
    return q.ring == 0 || (q.ring > 0 && q.ring * spec.spacing < thickness);
}

/// Particle masses of one internode: its real rind (an elliptical ring of the skin thickness)
/// and pith per unit length, at its mid-length section, times the layer spacing, shared by
/// that section's skin and pulp particles (all to the skin when the section holds no pulp).
/// One value per internode and material keeps the number of distinct particles small, which
/// the contact loop's property classes rely on.
std::pair<double, double> internodeMasses(const StalkSpec& spec, int internode)
{
    double mid = 0;
    for (int i = 0; i < internode - 1; ++i)
        mid += spec.internode_lengths[i];
    mid += 0.5 * spec.internode_lengths[internode - 1];
    const auto [dl, ds] = stalkDiameters(spec, mid);
    const double a = 0.5 * dl * spec.scale_long, b = 0.5 * ds * spec.scale_short;
    const double r = spec.particle_radius, d = spec.spacing;
    const double thickness = stalkSkinThickness(spec, internode);
    // the mean over the lattice's three layer offsets (one for the rings, which repeat)
    const int phases = spec.packing == StalkPacking::kHexCore ? 3 : 1;
    double skin = 0, pulp = 0;
    for (int layer = 0; layer < phases; ++layer)
    {
        auto pts = layerSection(spec, a, b, internode, layer);
        dropOverlaps(pts, d);
        for (const auto& q : pts)
            (isSkin(spec, q, thickness) ? skin : pulp) += 1.0 / phases;
    }
    const double t = std::min(thickness, b);
    const double pith_area = std::numbers::pi * (a - t) * (b - t);
    const double rind_area = std::numbers::pi * a * b - pith_area;
    double skin_mass = spec.rind_density * rind_area * d,
           pulp_mass = spec.pith_density * pith_area * d;
    if (pulp == 0)
        return {(skin_mass + pulp_mass) / std::max(skin, 1.0),
                spec.pith_density * 4.0 / 3.0 * std::numbers::pi * r * r * r};
    return {skin_mass / std::max(skin, 1.0), pulp_mass / pulp};
}

void validate(const StalkSpec& s)
{
    auto bad = [](const std::string& what) { throw std::invalid_argument(what); };
    const std::size_t n = s.internode_lengths.size();
    if (n == 0)
        bad("internode_lengths: expected at least one internode length");
    if (s.long_diameter.size() != n || s.short_diameter.size() != n)
        bad(fmt::format("long_diameters and short_diameters: expected {} values each (one per "
                        "internode), got {} and {}",
                        n, s.long_diameter.size(), s.short_diameter.size()));
    if (!(s.particle_radius > 0))
        bad("radius: expected a particle radius > 0 m");
    if (!(s.spacing >= 2 * s.particle_radius * (1 - 1e-12)))
        bad("spacing: expected a spacing of at least one particle diameter");
    for (std::size_t i = 0; i < n; ++i)
    {
        if (!(s.internode_lengths[i] > 0))
            bad(fmt::format("internode_lengths[{}]: expected a length > 0 m", i));
        if (!(s.short_diameter[i] > 0) || s.long_diameter[i] < s.short_diameter[i])
            bad(fmt::format("internode {}: expected long diameter >= short diameter > 0", i + 1));
    }
    if (!(s.scale_long > 0) || !(s.scale_short > 0))
        bad("axes_scale: expected two factors > 0");
    if (!(s.cut_from >= 0) || !(s.cut_to > s.cut_from))
        bad("cut: expected 0 <= start < end");
    if (s.skin_thickness.size() != 1 && s.skin_thickness.size() != n)
        bad(fmt::format("skin_thickness: expected one thickness or {} (one per internode), got {}",
                        n, s.skin_thickness.size()));
    for (std::size_t i = 0; i < s.skin_thickness.size(); ++i)
        if (!(s.skin_thickness[i] >= 0))
            bad(fmt::format("skin_thickness[{}]: expected a thickness >= 0 m", i));
    if (s.rind_density < 0 || s.pith_density < 0 || ((s.rind_density > 0) != (s.pith_density > 0)))
        bad("rind_density, pith_density: expected both > 0 kg/m^3 (or neither)");
    const bool thin = std::any_of(s.skin_thickness.begin(), s.skin_thickness.end(),
                                  [](double t) { return !(t > 0); });
    if (s.rind_density > 0 && thin)
        bad("skin_thickness: the rind mass needs a rind thickness > 0 m in every internode");
    if (s.pulp == s.lower_skin || s.pulp == s.upper_skin)
        bad("pulp: expected a material other than the skins");
}

} // namespace

std::pair<double, double> stalkDiameters(const StalkSpec& spec, double s)
{
    const auto& len = spec.internode_lengths;
    std::vector<double> mid;
    double start = 0;
    for (double l : len)
    {
        mid.push_back(start + 0.5 * l);
        start += l;
    }
    if (s <= mid.front())
        return {spec.long_diameter.front(), spec.short_diameter.front()};
    for (std::size_t i = 1; i < mid.size(); ++i)
        if (s <= mid[i])
        {
            const double f = (s - mid[i - 1]) / (mid[i] - mid[i - 1]);
            return {spec.long_diameter[i - 1] +
                        f * (spec.long_diameter[i] - spec.long_diameter[i - 1]),
                    spec.short_diameter[i - 1] +
                        f * (spec.short_diameter[i] - spec.short_diameter[i - 1])};
        }
    return {spec.long_diameter.back(), spec.short_diameter.back()};
}

int stalkInternode(const StalkSpec& spec, double s)
{
    double end = 0;
    for (std::size_t i = 0; i < spec.internode_lengths.size(); ++i)
    {
        end += spec.internode_lengths[i];
        if (s < end)
            return static_cast<int>(i) + 1;
    }
    return static_cast<int>(spec.internode_lengths.size());
}

double stalkSkinThickness(const StalkSpec& spec, int internode)
{
    if (spec.skin_thickness.size() == 1)
        return spec.skin_thickness.front();
    return spec.skin_thickness.at(static_cast<std::size_t>(internode - 1));
}

StalkBuild buildStalk(const StalkSpec& spec)
{
    validate(spec);
    double total = 0;
    for (double l : spec.internode_lengths)
        total += l;
    const double r = spec.particle_radius, d = spec.spacing;
    const double end = std::min(spec.cut_to, total);
    if (spec.cut_from + 2 * r > end)
        throw std::invalid_argument(fmt::format(
            "cut: the cut [{:.6g}, {:.6g}] m leaves no room for one layer of particles on a "
            "stalk {:.6g} m long",
            spec.cut_from, spec.cut_to, total));
    std::map<int, std::pair<double, double>> masses; // internode -> (skin, pulp) particle mass
    const bool real_mass = spec.rind_density > 0 && spec.pith_density > 0;
    StalkBuild out;
    for (int k = 0;; ++k)
    {
        const double s = spec.cut_from + r + k * d;
        if (s + r > end * (1 + 1e-12))
            break;
        const auto [dl, ds] = stalkDiameters(spec, s);
        const double a = 0.5 * dl * spec.scale_long, b = 0.5 * ds * spec.scale_short;
        const int internode = stalkInternode(spec, s);
        if (b - r < 0)
            throw std::invalid_argument(fmt::format(
                "internode {}: a section of {:.4g} x {:.4g} mm is narrower than one particle",
                internode, 2e3 * a, 2e3 * b));
        auto pts = layerSection(spec, a, b, internode, k);
        dropOverlaps(pts, d);
        const int skin_mat =
            internode >= spec.first_upper_internode ? spec.upper_skin : spec.lower_skin;
        StalkLayer layer{s, internode, 0, 0, 2 * a, 2 * b};
        const double thickness = stalkSkinThickness(spec, internode);
        if (real_mass && !masses.count(internode))
            masses[internode] = internodeMasses(spec, internode);
        for (const auto& q : pts)
        {
            const bool skin = isSkin(spec, q, thickness);
            (skin ? layer.skin : layer.pulp) += 1;
            const double mass =
                real_mass ? (skin ? masses[internode].first : masses[internode].second) : 0.0;
            out.particles.push_back({Vec3(q.p.x(), q.p.y(), s - spec.cut_from),
                                     skin ? skin_mat : spec.pulp, internode, q.ring, k, mass});
        }
        out.layers.push_back(layer);
    }
    return out;
}

} // namespace stalkdem
