#include "mesh_io/fixtures.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <stdexcept>

namespace stalkdem::mesh
{

// ---------------------------------------------------------------------------------------------
// Mass properties

Eigen::Matrix3d MassProperties::inertiaAbout(const Vec3& point) const
{
    // Parallel-axis theorem: I_P = I_C + m (|d|^2 E - d d^T), d from P to the centroid.
    const Vec3 d = centroid - point;
    return inertia + mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
}

double MassProperties::momentAbout(const Vec3& point, const Vec3& axis) const
{
    const Vec3 a = axis.normalized();
    return a.dot(inertiaAbout(point) * a);
}

MassProperties massProperties(const TriangleMesh& mesh, double density)
{
    // Every face (a, b, c) and the reference point o span a tetrahedron of signed volume
    // a.(b x c)/6 (vertices relative to o); summed over a closed surface the signed tetrahedra
    // cover the solid once (divergence theorem). For a tetrahedron with one vertex at the
    // origin, the integral of x over it is V (a + b + c)/4 and the integral of x x^T is
    // V/20 (a a^T + b b^T + c c^T + s s^T), s = a + b + c: the second moments of the uniform
    // distribution on a simplex with vertices v_i, (sum v_i v_i^T + s s^T) / ((n+1)(n+2)), n = 3.
    // A reference point on the mesh keeps the sums small (less cancellation far from the origin).
    MassProperties mp;
    if (mesh.vertices.empty())
        throw std::invalid_argument("massProperties: mesh \"" + mesh.name + "\" has no vertices");
    const Vec3 o = mesh.vertices.front();
    double volume = 0;
    Vec3 first = Vec3::Zero();
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    for (const auto& f : mesh.faces)
    {
        const Vec3 a = mesh.vertices.at(f[0]) - o;
        const Vec3 b = mesh.vertices.at(f[1]) - o;
        const Vec3 c = mesh.vertices.at(f[2]) - o;
        const double v = a.dot(b.cross(c)) / 6.0;
        const Vec3 s = a + b + c;
        volume += v;
        first += v * s / 4.0;
        second += (v / 20.0) *
                  (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
    }
    if (!(std::abs(volume) > 0.0))
        throw std::invalid_argument("massProperties: mesh \"" + mesh.name +
                                    "\" encloses no volume (not a closed surface)");
    const Vec3 centroid_rel = first / volume;
    // Second moments about the centroid, then the inertia tensor I = rho (tr(C) E - C).
    const Eigen::Matrix3d central = second - volume * centroid_rel * centroid_rel.transpose();
    mp.volume = volume;
    mp.mass = density * volume;
    mp.centroid = o + centroid_rel;
    mp.inertia = density * (central.trace() * Eigen::Matrix3d::Identity() - central);
    return mp;
}

namespace
{

constexpr double kPi = std::numbers::pi;

/// cos and sin with the values that are exactly 0 or +-1 in exact arithmetic made exact, so
/// that axis-aligned extremes of a polygon land on round numbers (and "-0" is never written).
std::array<double, 2> cosSin(double angle)
{
    auto snap = [](double x)
    {
        if (std::abs(x) < 1e-15)
            return 0.0;
        if (std::abs(x - 1.0) < 1e-15)
            return 1.0;
        if (std::abs(x + 1.0) < 1e-15)
            return -1.0;
        return x;
    };
    return {snap(std::cos(angle)), snap(std::sin(angle))};
}

/// Builds one mesh face by face. Corners with identical coordinates become one vertex, so
/// faces built from the same computed points share edges exactly. Each triangle is oriented
/// so that its normal points along the `outward` hint given with it (a generator states which
/// side is out, the builder gets the vertex order right).
class Builder
{
  public:
    explicit Builder(std::string name) { _mesh.name = std::move(name); }

    void triangle(const Vec3& a, Vec3 b, Vec3 c, const Vec3& outward)
    {
        const Vec3 n = (b - a).cross(c - a);
        const double nn = n.norm();
        if (!(nn > 0.0))
            throw std::logic_error("fixture generator: degenerate triangle in " + _mesh.name);
        const double cos_angle = n.dot(outward) / (nn * outward.norm());
        if (!(std::abs(cos_angle) > 1e-6))
            throw std::logic_error("fixture generator: orientation hint in the plane of a "
                                   "triangle of " +
                                   _mesh.name);
        if (cos_angle < 0.0)
            std::swap(b, c);
        _mesh.faces.push_back({index(a), index(b), index(c)});
    }

    /// A planar convex quadrilateral with corners in cyclic order.
    void quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, const Vec3& outward)
    {
        triangle(a, b, c, outward);
        triangle(a, c, d, outward);
    }

    TriangleMesh take() { return std::move(_mesh); }

  private:
    std::uint32_t index(const Vec3& p)
    {
        // + 0.0 turns -0.0 into +0.0, so the files never show "-0".
        const std::array<double, 3> key{p.x() + 0.0, p.y() + 0.0, p.z() + 0.0};
        const auto [it, inserted] =
            _index.emplace(key, static_cast<std::uint32_t>(_mesh.vertices.size()));
        if (inserted)
            _mesh.vertices.emplace_back(key[0], key[1], key[2]);
        return it->second;
    }

    TriangleMesh _mesh;
    std::map<std::array<double, 3>, std::uint32_t> _index;
};

/// Appends `part` to `into` as a separate component (no vertex is shared).
void append(TriangleMesh& into, const TriangleMesh& part)
{
    const auto offset = static_cast<std::uint32_t>(into.vertices.size());
    into.vertices.insert(into.vertices.end(), part.vertices.begin(), part.vertices.end());
    for (const auto& f : part.faces)
        into.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
}

/// A point of a solid of revolution: origin + h axis + r (cos e1 + sin e2).
struct AxisFrame
{
    Vec3 origin, axis, e1, e2;
    Vec3 at(double r, double h, const std::array<double, 2>& cs) const
    {
        return origin + h * axis + r * (cs[0] * e1 + cs[1] * e2);
    }
};

/// Revolves a profile of (r, h) points about the frame's axis with n sides (a polygon inscribed
/// in each circle). The profile runs from a point on the axis to a point on the axis with the
/// solid on its left (seen with r to the right and h up), so the result is closed; its outward
/// 2D normal on a profile segment (dr, dh) is (dh, -dr).
void revolve(Builder& b, const AxisFrame& f, const std::vector<std::array<double, 2>>& profile,
             int n)
{
    std::vector<std::array<double, 2>> cs(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k)
        cs[static_cast<std::size_t>(k)] = cosSin(2.0 * kPi * k / n);
    for (std::size_t i = 0; i + 1 < profile.size(); ++i)
    {
        const double ra = profile[i][0], ha = profile[i][1];
        const double rb = profile[i + 1][0], hb = profile[i + 1][1];
        const double nr = hb - ha, nh = -(rb - ra);
        for (int k = 0; k < n; ++k)
        {
            const auto& c0 = cs[static_cast<std::size_t>(k)];
            const auto& c1 = cs[static_cast<std::size_t>((k + 1) % n)];
            const Vec3 radial = ((c0[0] + c1[0]) * f.e1 + (c0[1] + c1[1]) * f.e2).normalized();
            const Vec3 hint = nr * radial + nh * f.axis;
            if (ra == 0.0)
                b.triangle(f.at(0.0, ha, c0), f.at(rb, hb, c0), f.at(rb, hb, c1), hint);
            else if (rb == 0.0)
                b.triangle(f.at(ra, ha, c0), f.at(ra, ha, c1), f.at(0.0, hb, c0), hint);
            else
                b.quad(f.at(ra, ha, c0), f.at(ra, ha, c1), f.at(rb, hb, c1), f.at(rb, hb, c0),
                       hint);
        }
    }
}

/// A closed cylinder of radius r from `base` along `axis` (unit) for `length`; e1, e2 complete
/// the axis to an orthonormal frame (axis-aligned choices keep the coordinates exact).
TriangleMesh cylinder(const std::string& name, const Vec3& base, const Vec3& axis, const Vec3& e1,
                      const Vec3& e2, double r, double length, int n)
{
    Builder b(name);
    revolve(b, AxisFrame{base, axis, e1, e2}, {{0.0, 0.0}, {r, 0.0}, {r, length}, {0.0, length}},
            n);
    return b.take();
}

/// A closed axis-aligned box.
TriangleMesh box(const std::string& name, const Vec3& lo, const Vec3& hi)
{
    Builder b(name);
    auto p = [&](int i, int j, int k)
    { return Vec3(i ? hi.x() : lo.x(), j ? hi.y() : lo.y(), k ? hi.z() : lo.z()); };
    b.quad(p(0, 0, 0), p(0, 1, 0), p(0, 1, 1), p(0, 0, 1), -Vec3::UnitX());
    b.quad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1), Vec3::UnitX());
    b.quad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1), -Vec3::UnitY());
    b.quad(p(0, 1, 0), p(1, 1, 0), p(1, 1, 1), p(0, 1, 1), Vec3::UnitY());
    b.quad(p(0, 0, 0), p(1, 0, 0), p(1, 1, 0), p(0, 1, 0), -Vec3::UnitZ());
    b.quad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1), Vec3::UnitZ());
    return b.take();
}

using Vec2 = Eigen::Vector2d;

/// A rectangle [u0, u1] x [v0, v1] with a circular hole (n-gon inscribed in the circle of
/// radius r about c, which lies inside the rectangle) as a planar triangulation. The outer
/// polygon has a point where each ray from c through a hole corner meets the rectangle, plus
/// the rectangle's corners, sorted by angle about c; the ring between the two polygons is
/// then "zipped" sector by sector: both polygons are star-shaped about c, so every triangle
/// lies in its own angular sector between the hole's chord and the rectangle's edge.
struct HoledRectangle
{
    std::vector<Vec2> outer, inner;        ///< both counter-clockwise about c
    std::vector<std::array<Vec2, 3>> ring; ///< triangles of the face between them
};

HoledRectangle holedRectangle(double u0, double u1, double v0, double v1, const Vec2& c, double r,
                              int n)
{
    struct Entry
    {
        double angle;
        Vec2 point;
        int ray; ///< hole corner index, or -1 for a rectangle corner
    };
    std::vector<Entry> entries;
    HoledRectangle h;
    const double inf = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k)
    {
        const double angle = 2.0 * kPi * k / n;
        const auto cs = cosSin(angle);
        h.inner.push_back(c + r * Vec2(cs[0], cs[1]));
        const double tu = cs[0] > 0 ? (u1 - c.x()) / cs[0] : cs[0] < 0 ? (u0 - c.x()) / cs[0] : inf;
        const double tv = cs[1] > 0 ? (v1 - c.y()) / cs[1] : cs[1] < 0 ? (v0 - c.y()) / cs[1] : inf;
        Vec2 hit;
        if (tu <= tv) // meets a side u = const: keep that coordinate exact
            hit = Vec2(cs[0] > 0 ? u1 : u0, std::clamp(c.y() + tu * cs[1], v0, v1));
        else
            hit = Vec2(std::clamp(c.x() + tv * cs[0], u0, u1), cs[1] > 0 ? v1 : v0);
        entries.push_back({angle, hit, k});
    }
    for (const Vec2& corner : {Vec2(u1, v0), Vec2(u1, v1), Vec2(u0, v1), Vec2(u0, v0)})
    {
        double angle = std::atan2(corner.y() - c.y(), corner.x() - c.x());
        if (angle < 0)
            angle += 2.0 * kPi;
        bool merged = false;
        for (auto& e : entries)
            if (e.ray >= 0 && std::abs(e.angle - angle) < 1e-9)
            {
                e.point = corner; // the ray runs through the corner: use it exactly
                merged = true;
            }
        if (!merged)
            entries.push_back({angle, corner, -1});
    }
    std::sort(entries.begin(), entries.end(),
              [](const Entry& a, const Entry& b) { return a.angle < b.angle; });
    std::vector<std::size_t> ray_at(static_cast<std::size_t>(n));
    for (std::size_t j = 0; j < entries.size(); ++j)
    {
        h.outer.push_back(entries[j].point);
        if (entries[j].ray >= 0)
            ray_at[static_cast<std::size_t>(entries[j].ray)] = j;
    }
    const std::size_t no = h.outer.size();
    for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k)
    {
        const std::size_t k1 = (k + 1) % static_cast<std::size_t>(n);
        const std::size_t j0 = ray_at[k];
        const std::size_t j1 = k1 == 0 ? ray_at[0] + no : ray_at[k1];
        for (std::size_t j = j0; j < j1; ++j)
            h.ring.push_back({h.inner[k], h.outer[j % no], h.outer[(j + 1) % no]});
        h.ring.push_back({h.inner[k], h.outer[j1 % no], h.inner[k1]});
    }
    return h;
}

/// Maps plane coordinates (u, v) and the height w to 3D, and plane directions likewise.
struct PlaneMap
{
    int iu, iv, iw; ///< which 3D axis each plane coordinate is
    Vec3 at(const Vec2& q, double w) const
    {
        Vec3 p;
        p[iu] = q.x();
        p[iv] = q.y();
        p[iw] = w;
        return p;
    }
    Vec3 dir(const Vec2& d, double dw) const { return at(d, dw); }
};

/// Fan of a polygon (star-shaped about `centre`) at height w, facing `up` (+1: +w, -1: -w).
void fan(Builder& b, const PlaneMap& m, const std::vector<Vec2>& polygon, const Vec2& centre,
         double w, double up)
{
    for (std::size_t j = 0; j < polygon.size(); ++j)
        b.triangle(m.at(centre, w), m.at(polygon[j], w), m.at(polygon[(j + 1) % polygon.size()], w),
                   m.dir(Vec2::Zero(), up));
}

/// Walls from w0 to w1 along a counter-clockwise polygon; `inward` makes them face the
/// polygon's inside (a hole's wall), otherwise they face out.
void walls(Builder& b, const PlaneMap& m, const std::vector<Vec2>& polygon, double w0, double w1,
           bool inward)
{
    for (std::size_t j = 0; j < polygon.size(); ++j)
    {
        const Vec2& q0 = polygon[j];
        const Vec2& q1 = polygon[(j + 1) % polygon.size()];
        const Vec2 d = q1 - q0;
        const Vec2 out(d.y(), -d.x()); // right of a counter-clockwise edge
        b.quad(m.at(q0, w0), m.at(q1, w0), m.at(q1, w1), m.at(q0, w1),
               m.dir(inward ? Vec2(-out) : out, 0.0));
    }
}

/// Collects out-of-range parameters with messages in mm.
class Checks
{
  public:
    void require(bool ok, const std::string& key, const std::string& message)
    {
        if (!ok)
            list.push_back({key, message});
    }
    void positive(const std::string& key, double value)
    {
        require(value > 0.0 && std::isfinite(value), key,
                fmt::format("expected a positive finite value, got {}", value));
    }
    void positiveLength(const std::string& key, double metres)
    {
        require(metres > 0.0 && std::isfinite(metres), key,
                fmt::format("expected a positive length, got {:.6g} mm", metres * 1e3));
    }
    void count(const std::string& key, int value, int lo, int hi)
    {
        require(value >= lo && value <= hi, key,
                fmt::format("expected an integer in [{}, {}], got {}", lo, hi, value));
    }
    std::vector<ParamProblem> list;
};

/// A length in mm with 6 significant digits; round-off below 1 nm prints as 0.
std::string mm(double metres)
{
    return fmt::format("{:.6g}", std::abs(metres) < 1e-9 ? 0.0 : metres * 1e3 + 0.0);
}

std::string mmVec(const Vec3& v)
{
    return fmt::format("({}, {}, {}) mm", mm(v.x()), mm(v.y()), mm(v.z()));
}

template <class Params> void requireValid(const std::string& fixture, const Params& p)
{
    const auto list = problems(p);
    if (!list.empty())
        throw InputError(
            fmt::format("fixture {}: {}: {}", fixture, list.front().key, list.front().message));
}

// ---------------------------------------------------------------------------------------------
// Impact tester

double headCentreZ(const ImpactTesterParams& p)
{
    return p.pivot.z() - p.arm_length - 0.5 * p.head_height;
}

TriangleMesh impactHammer(const ImpactTesterParams& p)
{
    Builder b("impact_tester_hammer");
    const double px = p.pivot.x(), py = p.pivot.y();
    const double z_head_top = p.pivot.z() - p.arm_length;
    const double z_head_bottom = z_head_top - p.head_height;
    const double z_arm_top = p.pivot.z() + p.arm_overhang;
    const double hx = 0.5 * p.head_width, hy = 0.5 * p.head_thickness;
    const double ax = 0.5 * p.arm_width, ay = 0.5 * p.arm_thickness;
    auto head = [&](int i, int j, int k)
    { return Vec3(px + (i ? hx : -hx), py + (j ? hy : -hy), k ? z_head_top : z_head_bottom); };
    auto arm = [&](int i, int j, int k)
    { return Vec3(px + (i ? ax : -ax), py + (j ? ay : -ay), k ? z_arm_top : z_head_top); };
    // Head: bottom and four sides.
    b.quad(head(0, 0, 0), head(1, 0, 0), head(1, 1, 0), head(0, 1, 0), -Vec3::UnitZ());
    b.quad(head(0, 0, 0), head(0, 1, 0), head(0, 1, 1), head(0, 0, 1), -Vec3::UnitX());
    b.quad(head(1, 0, 0), head(1, 1, 0), head(1, 1, 1), head(1, 0, 1), Vec3::UnitX());
    b.quad(head(0, 0, 0), head(1, 0, 0), head(1, 0, 1), head(0, 0, 1), -Vec3::UnitY());
    b.quad(head(0, 1, 0), head(1, 1, 0), head(1, 1, 1), head(0, 1, 1), Vec3::UnitY());
    // Head top: the frame between the head's outline and the arm's footprint (the arm's
    // bottom corners are the frame's inner corners, so the solid is one closed surface).
    const std::array<std::array<int, 2>, 4> ring{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
    for (int s = 0; s < 4; ++s)
    {
        const auto& c0 = ring[static_cast<std::size_t>(s)];
        const auto& c1 = ring[static_cast<std::size_t>((s + 1) % 4)];
        b.quad(head(c0[0], c0[1], 1), head(c1[0], c1[1], 1), arm(c1[0], c1[1], 0),
               arm(c0[0], c0[1], 0), Vec3::UnitZ());
    }
    // Arm: four sides and the top.
    b.quad(arm(0, 0, 0), arm(0, 1, 0), arm(0, 1, 1), arm(0, 0, 1), -Vec3::UnitX());
    b.quad(arm(1, 0, 0), arm(1, 1, 0), arm(1, 1, 1), arm(1, 0, 1), Vec3::UnitX());
    b.quad(arm(0, 0, 0), arm(1, 0, 0), arm(1, 0, 1), arm(0, 0, 1), -Vec3::UnitY());
    b.quad(arm(0, 1, 0), arm(1, 1, 0), arm(1, 1, 1), arm(0, 1, 1), Vec3::UnitY());
    b.quad(arm(0, 0, 1), arm(1, 0, 1), arm(1, 1, 1), arm(0, 1, 1), Vec3::UnitZ());
    return b.take();
}

TriangleMesh impactClamp(const ImpactTesterParams& p)
{
    // Block with a blind bore on the z axis, top face at z = 0.
    Builder b("impact_tester_clamp");
    const PlaneMap m{0, 1, 2};
    const double hx = 0.5 * p.clamp_width, hy = 0.5 * p.clamp_depth;
    const HoledRectangle h =
        holedRectangle(-hx, hx, -hy, hy, Vec2::Zero(), 0.5 * p.bore_diameter, p.segments);
    for (const auto& t : h.ring)
        b.triangle(m.at(t[0], 0.0), m.at(t[1], 0.0), m.at(t[2], 0.0), Vec3::UnitZ());
    walls(b, m, h.outer, -p.clamp_height, 0.0, false);
    fan(b, m, h.outer, Vec2::Zero(), -p.clamp_height, -1.0);
    walls(b, m, h.inner, -p.bore_depth, 0.0, true);
    fan(b, m, h.inner, Vec2::Zero(), -p.bore_depth, 1.0);
    TriangleMesh clamp = b.take();
    // Baseplate under the block: a second closed solid touching the block's bottom face.
    const double bx = 0.5 * p.base_width, by = 0.5 * p.base_depth;
    append(clamp, box("base", Vec3(-bx, -by, -p.clamp_height - p.base_thickness),
                      Vec3(bx, by, -p.clamp_height)));
    return clamp;
}

// ---------------------------------------------------------------------------------------------
// Crusher

/// The chamber's cross-section polygon in the x-z plane: the inscribed polygon of the circle,
/// with exact corners where the inlet and outlet walls meet it. Arcs in order: 0 inlet (top,
/// from x = inlet_x_max to inlet_x_min), 1 left wall, 2 outlet (bottom, from outlet_x_min to
/// outlet_x_max), 3 right wall back to the start. Arc a spans points start[a] .. start[a + 1]
/// (indices modulo the point count).
struct ChamberSection
{
    std::vector<Vec2> points; ///< (x, z)
    std::array<std::size_t, 5> start{};
};

ChamberSection chamberSection(const CrusherParams& p)
{
    const double r = 0.5 * p.chamber_diameter;
    auto on_circle = [&](double x, double sign)
    { return Vec2(x, sign * std::sqrt(r * r - x * x)); };
    auto angle_of = [](const Vec2& q)
    {
        const double a = std::atan2(q.y(), q.x());
        return a < 0 ? a + 2.0 * kPi : a;
    };
    const std::array<Vec2, 4> corners{on_circle(p.inlet_x_max, 1.0), on_circle(p.inlet_x_min, 1.0),
                                      on_circle(p.outlet_x_min, -1.0),
                                      on_circle(p.outlet_x_max, -1.0)};
    std::array<double, 5> angles{};
    for (std::size_t a = 0; a < 4; ++a)
        angles[a] = angle_of(corners[a]);
    angles[4] = angles[0] + 2.0 * kPi;
    const double step = 2.0 * kPi / p.chamber_segments;
    ChamberSection s;
    for (std::size_t a = 0; a < 4; ++a)
    {
        s.start[a] = s.points.size();
        s.points.push_back(corners[a]);
        const double span = angles[a + 1] - angles[a];
        const int m = std::max(1, static_cast<int>(std::ceil(span / step - 1e-9)));
        for (int j = 1; j < m; ++j)
        {
            const auto cs = cosSin(angles[a] + span * j / m);
            s.points.emplace_back(r * cs[0], r * cs[1]);
        }
    }
    s.start[4] = s.points.size();
    return s;
}

TriangleMesh chamberShell(const CrusherParams& p, const ChamberSection& s)
{
    Builder b("crusher_chamber");
    const std::size_t n = s.points.size();
    const double hw = 0.5 * p.chamber_width;
    auto at = [&](std::size_t i, double y)
    {
        const Vec2& q = s.points[i % n];
        return Vec3(q.x(), y, q.y());
    };
    // Cylindrical walls left and right of the openings, normals towards the axis.
    for (std::size_t arc : {std::size_t{1}, std::size_t{3}})
        for (std::size_t i = s.start[arc]; i < s.start[arc + 1]; ++i)
        {
            const Vec2 mid = s.points[i % n] + s.points[(i + 1) % n];
            b.quad(at(i, -hw), at(i + 1, -hw), at(i + 1, hw), at(i, hw),
                   -Vec3(mid.x(), 0.0, mid.y()));
        }
    // End walls (full discs), normals into the chamber.
    for (double sign : {-1.0, 1.0})
        for (std::size_t i = 0; i < n; ++i)
            b.triangle(Vec3(0.0, sign * hw, 0.0), at(i, sign * hw), at(i + 1, sign * hw),
                       Vec3(0.0, -sign, 0.0));
    return b.take();
}

/// The chute above arc 0 (to z = end, end > radius) or the duct below arc 2 (end < -radius):
/// walls x = const at the arc's ends and the end walls' continuations at y = +-width/2, normals
/// into the duct.
TriangleMesh duct(const std::string& name, const CrusherParams& p, const ChamberSection& s,
                  std::size_t arc, double end)
{
    Builder b(name);
    const std::size_t n = s.points.size();
    const double hw = 0.5 * p.chamber_width;
    auto at = [&](std::size_t i, double y)
    { return Vec3(s.points[i % n].x(), y, s.points[i % n].y()); };
    auto cap = [&](std::size_t i, double y) { return Vec3(s.points[i % n].x(), y, end); };
    const std::size_t i0 = s.start[arc], i1 = s.start[arc + 1];
    for (double sign : {-1.0, 1.0})
        for (std::size_t i = i0; i < i1; ++i)
            b.quad(at(i, sign * hw), at(i + 1, sign * hw), cap(i + 1, sign * hw), cap(i, sign * hw),
                   Vec3(0.0, -sign, 0.0));
    // The duct's inside lies between the two side walls' x.
    const double x0 = s.points[i0 % n].x(), x1 = s.points[i1 % n].x();
    for (const auto& [i, x_other] : {std::pair{i0, x1}, std::pair{i1, x0}})
        b.quad(at(i, -hw), at(i, hw), cap(i, hw), cap(i, -hw),
               Vec3(x_other - s.points[i % n].x(), 0.0, 0.0));
    return b.take();
}

/// The plate across the chute at z = inlet_lid_z, from wall to wall, normal down (into the
/// chute, where the fragments come from). It stands for the feed rollers and their housing:
/// a fed stalk passes it (particles held by the feed touch no body), fragments thrown back up
/// the chute stop at it instead of leaving the machine.
TriangleMesh chuteLid(const CrusherParams& p)
{
    Builder b("crusher_inlet_lid");
    const double hw = 0.5 * p.chamber_width, z = p.inlet_lid_z;
    b.quad(Vec3(p.inlet_x_min, -hw, z), Vec3(p.inlet_x_max, -hw, z), Vec3(p.inlet_x_max, hw, z),
           Vec3(p.inlet_x_min, hw, z), Vec3(0.0, 0.0, -1.0));
    return b.take();
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Impact tester (public)

ImpactHammerLayout impactHammerLayout(const ImpactTesterParams& p)
{
    ImpactHammerLayout l;
    l.pivot = p.pivot;
    l.axis = Vec3::UnitX();
    l.face_centre = Vec3(p.pivot.x(), p.pivot.y() + 0.5 * p.head_thickness, headCentreZ(p));
    l.face_normal = Vec3::UnitY();
    return l;
}

std::vector<ParamProblem> problems(const ImpactTesterParams& p)
{
    Checks c;
    c.count("segments", p.segments, 8, 4096);
    for (const auto& [key, v] : std::initializer_list<std::pair<const char*, double>>{
             {"arm_length", p.arm_length},
             {"arm_overhang", p.arm_overhang},
             {"arm_width", p.arm_width},
             {"arm_thickness", p.arm_thickness},
             {"head_width", p.head_width},
             {"head_thickness", p.head_thickness},
             {"head_height", p.head_height},
             {"clamp_width", p.clamp_width},
             {"clamp_depth", p.clamp_depth},
             {"clamp_height", p.clamp_height},
             {"bore_diameter", p.bore_diameter},
             {"bore_depth", p.bore_depth},
             {"base_width", p.base_width},
             {"base_depth", p.base_depth},
             {"base_thickness", p.base_thickness},
             {"stalk_protrusion", p.stalk_protrusion}})
        c.positiveLength(key, v);
    c.positive("density", p.density);
    c.require(p.pivot.allFinite(), "pivot", "expected finite coordinates");
    if (!c.list.empty())
        return c.list;
    c.require(p.arm_width < p.head_width, "arm_width",
              fmt::format("the arm ({} mm) must be narrower than the head ({} mm)", mm(p.arm_width),
                          mm(p.head_width)));
    c.require(p.arm_thickness < p.head_thickness, "arm_thickness",
              fmt::format("the arm ({} mm) must be thinner than the head ({} mm)",
                          mm(p.arm_thickness), mm(p.head_thickness)));
    const double head_bottom = headCentreZ(p) - 0.5 * p.head_height;
    c.require(head_bottom > 0.0, "pivot",
              fmt::format("the hanging head's bottom is at z = {} mm: it must pass above the "
                          "clamp's top face z = 0 (raise the pivot or shorten the arm)",
                          mm(head_bottom)));
    c.require(headCentreZ(p) < p.stalk_protrusion, "stalk_protrusion",
              fmt::format("the stalk top (z = {} mm) must be above the impact face centre "
                          "(z = {} mm)",
                          mm(p.stalk_protrusion), mm(headCentreZ(p))));
    c.require(p.bore_diameter < std::min(p.clamp_width, p.clamp_depth), "bore_diameter",
              fmt::format("the bore ({} mm) must be narrower than the clamp block ({} x {} mm)",
                          mm(p.bore_diameter), mm(p.clamp_width), mm(p.clamp_depth)));
    c.require(p.bore_depth < p.clamp_height, "bore_depth",
              fmt::format("the bore ({} mm) must be shallower than the block ({} mm)",
                          mm(p.bore_depth), mm(p.clamp_height)));
    c.require(p.base_width > p.clamp_width, "base_width",
              fmt::format("the baseplate ({} mm) must be wider than the block ({} mm)",
                          mm(p.base_width), mm(p.clamp_width)));
    c.require(p.base_depth > p.clamp_depth, "base_depth",
              fmt::format("the baseplate ({} mm) must be deeper than the block ({} mm)",
                          mm(p.base_depth), mm(p.clamp_depth)));
    return c.list;
}

FixtureSet impactTester(const ImpactTesterParams& p)
{
    requireValid("impact_tester", p);
    FixtureSet set;
    set.name = "impact_tester";
    set.parts.push_back({"impact_tester_hammer.stl", impactHammer(p), true});
    set.parts.push_back({"impact_tester_clamp.stl", impactClamp(p), true});
    const auto l = impactHammerLayout(p);
    const auto mp = massProperties(set.parts[0].mesh, p.density);
    set.notes.push_back(fmt::format("pivot axis through {} along +x; impact face centre {} "
                                    "with the hammer hanging down, normal +y (swing direction)",
                                    mmVec(l.pivot), mmVec(l.face_centre)));
    set.notes.push_back(fmt::format(
        "hammer at {} kg/m^3: volume {:.6g} cm^3, mass {:.6g} kg, centre of mass {}, "
        "moment of inertia about the pivot axis {:.6g} kg m^2",
        p.density, mp.volume * 1e6, mp.mass, mmVec(mp.centroid), mp.momentAbout(l.pivot, l.axis)));
    set.notes.push_back(fmt::format("stalk on the z axis from the bore bottom z = -{} mm to the "
                                    "top z = {} mm (protrusion); bore diameter {} mm",
                                    mm(p.bore_depth), mm(p.stalk_protrusion), mm(p.bore_diameter)));
    return set;
}

// ---------------------------------------------------------------------------------------------
// Bending

std::vector<ParamProblem> problems(const BendingParams& p)
{
    Checks c;
    c.count("segments", p.segments, 8, 4096);
    c.positiveLength("span", p.span);
    c.positiveLength("support_diameter", p.support_diameter);
    c.positiveLength("press_diameter", p.press_diameter);
    c.positiveLength("rod_length", p.rod_length);
    c.positiveLength("press_bottom", p.press_bottom);
    if (!c.list.empty())
        return c.list;
    c.require(p.span > p.support_diameter, "span",
              fmt::format("the span ({} mm) must exceed the support diameter ({} mm)", mm(p.span),
                          mm(p.support_diameter)));
    return c.list;
}

FixtureSet bending(const BendingParams& p)
{
    requireValid("bending", p);
    FixtureSet set;
    set.name = "bending";
    const double rs = 0.5 * p.support_diameter, rp = 0.5 * p.press_diameter;
    const double y0 = -0.5 * p.rod_length;
    auto rod = [&](const std::string& name, double x, double z, double r)
    {
        // Axis along +y; e1 = +z, e2 = +x (z x x = y), so the polygon has a corner on top.
        return cylinder(name, Vec3(x, y0, z), Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX(), r,
                        p.rod_length, p.segments);
    };
    set.parts.push_back(
        {"bending_support_left.stl", rod("bending_support_left", -0.5 * p.span, -rs, rs), true});
    set.parts.push_back(
        {"bending_support_right.stl", rod("bending_support_right", 0.5 * p.span, -rs, rs), true});
    set.parts.push_back(
        {"bending_press.stl", rod("bending_press", 0.0, p.press_bottom + rp, rp), true});
    set.notes.push_back(fmt::format("support axes along y at x = -{0} and +{0} mm, z = -{1} mm "
                                    "(tops at z = 0); span {2} mm",
                                    mm(0.5 * p.span), mm(rs), mm(p.span)));
    set.notes.push_back(fmt::format("pressing rod axis along y at x = 0, z = {} mm (lowest line "
                                    "z = {} mm); it moves in -z",
                                    mm(p.press_bottom + rp), mm(p.press_bottom)));
    return set;
}

// ---------------------------------------------------------------------------------------------
// Compression

std::vector<ParamProblem> problems(const CompressionParams& p)
{
    Checks c;
    c.positiveLength("plate_length", p.plate_length);
    c.positiveLength("plate_width", p.plate_width);
    c.positiveLength("plate_thickness", p.plate_thickness);
    c.positiveLength("gap", p.gap);
    return c.list;
}

FixtureSet compression(const CompressionParams& p)
{
    requireValid("compression", p);
    FixtureSet set;
    set.name = "compression";
    const double hx = 0.5 * p.plate_length, hy = 0.5 * p.plate_width;
    set.parts.push_back(
        {"compression_lower.stl",
         box("compression_lower", Vec3(-hx, -hy, -p.plate_thickness), Vec3(hx, hy, 0.0)), true});
    set.parts.push_back(
        {"compression_upper.stl",
         box("compression_upper", Vec3(-hx, -hy, p.gap), Vec3(hx, hy, p.gap + p.plate_thickness)),
         true});
    set.notes.push_back(fmt::format("lower plate top face z = 0, upper plate bottom face z = {} "
                                    "mm; the upper plate moves in -z",
                                    mm(p.gap)));
    return set;
}

// ---------------------------------------------------------------------------------------------
// Crusher

CrusherLayout crusherLayout(const CrusherParams& p)
{
    CrusherLayout l;
    l.rotor_half_length = 0.5 * p.chamber_width - p.end_clearance;
    const double pitch =
        p.disc_count > 1 ? (2.0 * l.rotor_half_length - p.disc_thickness) / (p.disc_count - 1) : 0;
    for (int g = 0; g + 1 < p.disc_count; ++g)
    {
        const double lo = -l.rotor_half_length + g * pitch + p.disc_thickness;
        const double hi = -l.rotor_half_length + (g + 1) * pitch;
        l.gap_y_min.push_back(lo);
        l.gap_y_max.push_back(hi);
        for (int j = 0; j < p.hammers_per_gap; ++j)
            l.hammer_y.push_back(lo + (j + 0.5) * (hi - lo) / p.hammers_per_gap);
    }
    for (int k = 0; k < p.pin_count; ++k)
        l.pin_angles.push_back(p.pin_phase + 2.0 * kPi * k / p.pin_count);
    l.pin_radius_position = 0.5 * p.pin_circle_diameter;
    l.hammer_tip_radius = l.pin_radius_position + p.hammer_length - p.hole_offset;
    l.hammer_corner_radius = std::hypot(l.hammer_tip_radius, 0.5 * p.hammer_width);
    return l;
}

std::vector<ParamProblem> problems(const CrusherParams& p)
{
    Checks c;
    c.count("chamber_segments", p.chamber_segments, 16, 4096);
    c.count("rotor_segments", p.rotor_segments, 8, 4096);
    c.count("pin_segments", p.pin_segments, 6, 4096);
    c.count("hole_segments", p.hole_segments, 6, 4096);
    c.count("disc_count", p.disc_count, 2, 1000);
    c.count("pin_count", p.pin_count, 1, 1000);
    c.count("hammers_per_gap", p.hammers_per_gap, 1, 1000);
    for (const auto& [key, v] : std::initializer_list<std::pair<const char*, double>>{
             {"chamber_diameter", p.chamber_diameter},
             {"chamber_width", p.chamber_width},
             {"shaft_diameter", p.shaft_diameter},
             {"disc_diameter", p.disc_diameter},
             {"disc_thickness", p.disc_thickness},
             {"end_clearance", p.end_clearance},
             {"pin_circle_diameter", p.pin_circle_diameter},
             {"pin_diameter", p.pin_diameter},
             {"hammer_length", p.hammer_length},
             {"hammer_width", p.hammer_width},
             {"hammer_thickness", p.hammer_thickness},
             {"hole_diameter", p.hole_diameter},
             {"hole_offset", p.hole_offset}})
        c.positiveLength(key, v);
    c.positive("density", p.density);
    for (const auto& [key, v] :
         std::initializer_list<std::pair<const char*, double>>{{"inlet_x_min", p.inlet_x_min},
                                                               {"inlet_x_max", p.inlet_x_max},
                                                               {"inlet_top", p.inlet_top},
                                                               {"inlet_lid_z", p.inlet_lid_z},
                                                               {"outlet_x_min", p.outlet_x_min},
                                                               {"outlet_x_max", p.outlet_x_max},
                                                               {"outlet_bottom", p.outlet_bottom},
                                                               {"pin_phase_deg", p.pin_phase}})
        c.require(std::isfinite(v), key, "expected a finite value");
    if (!c.list.empty())
        return c.list;
    const double r = 0.5 * p.chamber_diameter;
    auto inside = [&](const char* key, double x)
    {
        c.require(std::abs(x) < r, key,
                  fmt::format("expected a value inside the chamber, |x| < {} mm, got {} mm", mm(r),
                              mm(x)));
    };
    inside("inlet_x_min", p.inlet_x_min);
    inside("inlet_x_max", p.inlet_x_max);
    inside("outlet_x_min", p.outlet_x_min);
    inside("outlet_x_max", p.outlet_x_max);
    c.require(p.inlet_x_min < p.inlet_x_max, "inlet_x_max",
              fmt::format("expected more than inlet_x_min = {} mm", mm(p.inlet_x_min)));
    c.require(p.outlet_x_min < p.outlet_x_max, "outlet_x_max",
              fmt::format("expected more than outlet_x_min = {} mm", mm(p.outlet_x_min)));
    c.require(p.inlet_top > r, "inlet_top",
              fmt::format("the chute's top must be above the chamber (z > {} mm)", mm(r)));
    c.require(p.inlet_lid_z > r && p.inlet_lid_z <= p.inlet_top, "inlet_lid_z",
              fmt::format("the lid must close the chute above the chamber: expected {} mm < "
                          "inlet_lid_z <= inlet_top = {} mm",
                          mm(r), mm(p.inlet_top)));
    c.require(p.outlet_bottom < -r, "outlet_bottom",
              fmt::format("the outlet's end must be below the chamber (z < -{} mm)", mm(r)));
    if (!c.list.empty())
        return c.list;
    const auto l = crusherLayout(p);
    c.require(l.rotor_half_length > 0.0, "end_clearance",
              fmt::format("expected less than half the chamber width ({} mm)",
                          mm(0.5 * p.chamber_width)));
    c.require(p.disc_count * p.disc_thickness < 2.0 * l.rotor_half_length, "disc_thickness",
              fmt::format("{} discs of {} mm do not fit on the {} mm rotor", p.disc_count,
                          mm(p.disc_thickness), mm(2.0 * l.rotor_half_length)));
    c.require(p.disc_diameter < p.chamber_diameter, "disc_diameter",
              fmt::format("the discs must fit in the chamber ({} mm)", mm(p.chamber_diameter)));
    c.require(p.shaft_diameter < p.disc_diameter, "shaft_diameter",
              fmt::format("the shaft must be thinner than the discs ({} mm)", mm(p.disc_diameter)));
    c.require(l.pin_radius_position + 0.5 * p.pin_diameter < 0.5 * p.disc_diameter,
              "pin_circle_diameter",
              fmt::format("the pins (circle {} mm, diameter {} mm) must lie within the discs "
                          "({} mm)",
                          mm(p.pin_circle_diameter), mm(p.pin_diameter), mm(p.disc_diameter)));
    c.require(
        p.hole_diameter > p.pin_diameter, "hole_diameter",
        fmt::format("the hammer's hole must be wider than the pin ({} mm)", mm(p.pin_diameter)));
    c.require(p.hole_diameter < p.hammer_width, "hole_diameter",
              fmt::format("the hole must be narrower than the hammer ({} mm)", mm(p.hammer_width)));
    c.require(p.hole_offset > 0.5 * p.hole_diameter, "hole_offset",
              fmt::format("the hole (radius {} mm) must lie inside the hammer's inner end",
                          mm(0.5 * p.hole_diameter)));
    c.require(p.hammer_length - p.hole_offset > 0.5 * p.hole_diameter, "hammer_length",
              fmt::format("the hole (radius {} mm, {} mm from the inner end) must lie inside "
                          "the hammer",
                          mm(0.5 * p.hole_diameter), mm(p.hole_offset)));
    c.require(l.pin_radius_position - p.hole_offset > 0.5 * p.shaft_diameter, "hole_offset",
              fmt::format("the hammers' inner ends (radius {} mm) must clear the shaft ({} mm)",
                          mm(l.pin_radius_position - p.hole_offset), mm(0.5 * p.shaft_diameter)));
    c.require(l.hammer_corner_radius < r, "hammer_length",
              fmt::format("the hammer tips' corners (radius {} mm) must clear the chamber wall "
                          "(radius {} mm)",
                          mm(l.hammer_corner_radius), mm(r)));
    if (p.pin_count > 1)
        c.require(0.5 * p.hammer_width <
                      (l.pin_radius_position - p.hole_offset) * std::sin(kPi / p.pin_count),
                  "pin_count",
                  fmt::format("hammers {} mm wide on {} pins overlap at their inner ends",
                              mm(p.hammer_width), p.pin_count));
    if (!l.gap_y_min.empty())
    {
        const double gap = l.gap_y_max[0] - l.gap_y_min[0];
        c.require(p.hammers_per_gap * p.hammer_thickness < gap, "hammer_thickness",
                  fmt::format("{} hammers of {} mm do not fit in a {} mm gap between discs",
                              p.hammers_per_gap, mm(p.hammer_thickness), mm(gap)));
    }
    return c.list;
}

TriangleMesh crusherHammer(const CrusherParams& p)
{
    requireValid("crusher", p);
    // Plate in the x-z plane, thickness along y; the pin hole's axis is the y axis.
    Builder b("crusher_hammer");
    const PlaneMap m{0, 2, 1};
    const double hz = 0.5 * p.hammer_width, hy = 0.5 * p.hammer_thickness;
    const HoledRectangle h =
        holedRectangle(-p.hole_offset, p.hammer_length - p.hole_offset, -hz, hz, Vec2::Zero(),
                       0.5 * p.hole_diameter, p.hole_segments);
    for (double sign : {-1.0, 1.0})
        for (const auto& t : h.ring)
            b.triangle(m.at(t[0], sign * hy), m.at(t[1], sign * hy), m.at(t[2], sign * hy),
                       Vec3(0.0, sign, 0.0));
    walls(b, m, h.outer, -hy, hy, false);
    walls(b, m, h.inner, -hy, hy, true);
    return b.take();
}

FixtureSet crusher(const CrusherParams& p)
{
    requireValid("crusher", p);
    FixtureSet set;
    set.name = "crusher";
    const auto l = crusherLayout(p);
    const AxisFrame axis_y{Vec3::Zero(), Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX()};

    // Rotor: shaft and discs as one solid of revolution about y. Disc d spans
    // [y_d, y_d + thickness]; the outer discs' outer faces are the rotor's ends.
    const double rs = 0.5 * p.shaft_diameter, rd = 0.5 * p.disc_diameter;
    const double lh = l.rotor_half_length;
    std::vector<std::array<double, 2>> profile{{0.0, -lh}, {rd, -lh}, {rd, -lh + p.disc_thickness}};
    for (std::size_t g = 0; g < l.gap_y_min.size(); ++g)
    {
        profile.push_back({rs, l.gap_y_min[g]});
        profile.push_back({rs, l.gap_y_max[g]});
        profile.push_back({rd, l.gap_y_max[g]});
        profile.push_back({rd, l.gap_y_max[g] + p.disc_thickness});
    }
    profile.push_back({0.0, lh});
    Builder rotor("crusher_rotor");
    revolve(rotor, axis_y, profile, p.rotor_segments);
    set.parts.push_back({"crusher_rotor.stl", rotor.take(), true});

    // Pins: one closed cylinder per pin and gap, from disc face to disc face.
    TriangleMesh pins;
    pins.name = "crusher_pins";
    for (std::size_t g = 0; g < l.gap_y_min.size(); ++g)
        for (double phi : l.pin_angles)
        {
            const auto cs = cosSin(phi);
            const Vec3 base(l.pin_radius_position * cs[0], l.gap_y_min[g],
                            l.pin_radius_position * cs[1]);
            append(pins,
                   cylinder("pin", base, Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX(),
                            0.5 * p.pin_diameter, l.gap_y_max[g] - l.gap_y_min[g], p.pin_segments));
        }
    set.parts.push_back({"crusher_pins.stl", std::move(pins), true});

    // Hammers: the single hammer in its frame, and every hammer at its place, hanging
    // radially outward: local +x -> (cos phi, 0, sin phi), local z -> (-sin phi, 0, cos phi).
    const TriangleMesh hammer = crusherHammer(p);
    TriangleMesh hammers;
    hammers.name = "crusher_hammers";
    for (double y : l.hammer_y)
        for (double phi : l.pin_angles)
        {
            const auto cs = cosSin(phi);
            const Vec3 t(l.pin_radius_position * cs[0], y, l.pin_radius_position * cs[1]);
            TriangleMesh placed = hammer;
            for (Vec3& v : placed.vertices)
            {
                const Vec3 local = v;
                v = Vec3(cs[0] * local.x() - cs[1] * local.z() + t.x() + 0.0, local.y() + t.y(),
                         cs[1] * local.x() + cs[0] * local.z() + t.z() + 0.0);
            }
            append(hammers, placed);
        }
    set.parts.push_back({"crusher_hammer.stl", hammer, true});
    set.parts.push_back({"crusher_hammers.stl", std::move(hammers), true});

    // Chamber, inlet chute and outlet duct: open shells sharing the cross-section polygon.
    const ChamberSection s = chamberSection(p);
    set.parts.push_back({"crusher_chamber.stl", chamberShell(p, s), false});
    set.parts.push_back({"crusher_inlet.stl", duct("crusher_inlet", p, s, 0, p.inlet_top), false});
    set.parts.push_back(
        {"crusher_outlet.stl", duct("crusher_outlet", p, s, 2, p.outlet_bottom), false});
    set.parts.push_back({"crusher_inlet_lid.stl", chuteLid(p), false});

    // Derived data.
    set.notes.push_back(fmt::format("rotor axis = y axis; rotor |y| <= {} mm; chamber radius {} "
                                    "mm; hammer tip radius {} mm (tip corners {} mm)",
                                    mm(lh), mm(0.5 * p.chamber_diameter), mm(l.hammer_tip_radius),
                                    mm(l.hammer_corner_radius)));
    for (std::size_t k = 0; k < l.pin_angles.size(); ++k)
    {
        const auto cs = cosSin(l.pin_angles[k]);
        set.notes.push_back(fmt::format("pin {}: angle {:.6g} deg from +x towards +z, axis "
                                        "through (x, z) = ({}, {}) mm, parallel to y",
                                        k, l.pin_angles[k] * 180.0 / kPi,
                                        mm(l.pin_radius_position * cs[0]),
                                        mm(l.pin_radius_position * cs[1])));
    }
    std::vector<std::string> ys;
    for (double y : l.hammer_y)
        ys.push_back(mm(y));
    set.notes.push_back(fmt::format("hammer mid-planes y = [{}] mm on every pin; "
                                    "crusher_hammers.stl holds them ordered by y, then by pin",
                                    fmt::join(ys, ", ")));
    const auto mh = massProperties(hammer, p.density);
    set.notes.push_back(fmt::format(
        "one hammer at {} kg/m^3: mass {:.6g} kg, centre of mass {} in its frame, moment of "
        "inertia about its pin axis (y) {:.6g} kg m^2, about its centre of mass {:.6g} kg m^2",
        p.density, mh.mass, mmVec(mh.centroid), mh.momentAbout(Vec3::Zero(), Vec3::UnitY()),
        mh.momentAbout(mh.centroid, Vec3::UnitY())));
    const auto mr = massProperties(set.parts[0].mesh, p.density);
    set.notes.push_back(fmt::format("rotor (shaft and discs) at {} kg/m^3: mass {:.6g} kg, moment "
                                    "of inertia about the axis {:.6g} kg m^2",
                                    p.density, mr.mass,
                                    mr.momentAbout(Vec3::Zero(), Vec3::UnitY())));
    return set;
}

} // namespace stalkdem::mesh
