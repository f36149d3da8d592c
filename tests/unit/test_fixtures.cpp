/// Fixture generators (mesh_io/fixtures.hpp), the STL writer and the geometry deck.
/// Geometry is checked against values computed here: topology (every edge of a closed solid in
/// exactly two faces, traversed once each way = consistent orientation; Euler characteristic),
/// signed volume by this file's own divergence-theorem sum (> 0: normals point out), volumes
/// against the analytic volume of the inscribed polygon prisms (exact up to round-off,
/// tolerance 1e-12 relative) and of the true cylinders (within the faceting error), and the
/// key dimensions (bending span 60 mm from the paper; the assumed sizes of
/// runs/geometry/fixtures.toml restated here as literals).

#include "deck/geometry_deck.hpp"
#include "mesh_io/fixtures.hpp"
#include "mesh_io/stl_io.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

using stalkdem::InputError;
using stalkdem::Vec3;
using stalkdem::mesh::FixturePart;
using stalkdem::mesh::FixtureSet;
using stalkdem::mesh::TriangleMesh;

namespace
{

constexpr double kPi = std::numbers::pi;
constexpr double kMm = 1e-3;

// ---- independent mesh analysis -------------------------------------------------------------

struct Topology
{
    std::size_t faces = 0, vertices_used = 0, edges = 0;
    std::size_t boundary_edges = 0;   ///< undirected edges in one face
    std::size_t overused_edges = 0;   ///< undirected edges in more than two faces
    std::size_t misoriented = 0;      ///< directed edges used twice (faces disagree)
    std::size_t degenerate_faces = 0; ///< zero area or repeated vertex
    std::size_t components = 0;       ///< connected through shared edges
    long euler() const
    {
        return static_cast<long>(vertices_used) - static_cast<long>(edges) +
               static_cast<long>(faces);
    }
    bool closed() const
    {
        return boundary_edges == 0 && overused_edges == 0 && misoriented == 0 &&
               degenerate_faces == 0;
    }
};

Topology topology(const TriangleMesh& m)
{
    Topology t;
    t.faces = m.faces.size();
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>> undirected;
    std::set<std::uint32_t> used;
    for (std::size_t f = 0; f < m.faces.size(); ++f)
    {
        const auto& tri = m.faces[f];
        const Vec3 n = (m.vertices[tri[1]] - m.vertices[tri[0]])
                           .cross(m.vertices[tri[2]] - m.vertices[tri[0]]);
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || !(n.norm() > 0))
            ++t.degenerate_faces;
        for (int k = 0; k < 3; ++k)
        {
            const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
            used.insert(a);
            ++directed[{a, b}];
            undirected[{std::min(a, b), std::max(a, b)}].push_back(f);
        }
    }
    t.vertices_used = used.size();
    t.edges = undirected.size();
    for (const auto& [e, c] : directed)
        if (c > 1)
            ++t.misoriented;
    // Components by union-find over faces sharing an edge.
    std::vector<std::size_t> parent(m.faces.size());
    for (std::size_t i = 0; i < parent.size(); ++i)
        parent[i] = i;
    auto find = [&](std::size_t x)
    {
        while (parent[x] != x)
            x = parent[x] = parent[parent[x]];
        return x;
    };
    for (const auto& [e, fs] : undirected)
    {
        if (fs.size() == 1)
            ++t.boundary_edges;
        if (fs.size() > 2)
            ++t.overused_edges;
        for (std::size_t i = 1; i < fs.size(); ++i)
            parent[find(fs[i])] = find(fs[0]);
    }
    for (std::size_t i = 0; i < parent.size(); ++i)
        t.components += find(i) == i;
    return t;
}

/// Signed enclosed volume, sum of a.(b x c)/6 over the faces.
double signedVolume(const TriangleMesh& m)
{
    double v = 0;
    for (const auto& f : m.faces)
        v += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6.0;
    return v;
}

/// Volume centroid, sum of the tetrahedra's centroids weighted by their signed volumes.
Vec3 volumeCentroid(const TriangleMesh& m)
{
    double v = 0;
    Vec3 s = Vec3::Zero();
    for (const auto& f : m.faces)
    {
        const Vec3 &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
        const double dv = a.dot(b.cross(c)) / 6.0;
        v += dv;
        s += dv * (a + b + c) / 4.0;
    }
    return s / v;
}

Vec3 faceNormal(const TriangleMesh& m, const std::array<std::uint32_t, 3>& f)
{
    return (m.vertices[f[1]] - m.vertices[f[0]])
        .cross(m.vertices[f[2]] - m.vertices[f[0]])
        .normalized();
}

double faceArea(const TriangleMesh& m, const std::array<std::uint32_t, 3>& f)
{
    return 0.5 *
           (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]).norm();
}

/// Bounding box.
std::pair<Vec3, Vec3> bounds(const TriangleMesh& m)
{
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const auto& v : m.vertices)
    {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    return {lo, hi};
}

/// Area of the regular n-gon inscribed in a circle of radius r.
double polygonArea(double r, int n)
{
    return 0.5 * n * std::sin(2.0 * kPi / n) * r * r;
}

/// Splits a mesh into its edge-connected components (each with its own vertex array).
std::vector<TriangleMesh> components(const TriangleMesh& m)
{
    std::vector<std::size_t> parent(m.vertices.size());
    for (std::size_t i = 0; i < parent.size(); ++i)
        parent[i] = i;
    auto find = [&](std::size_t x)
    {
        while (parent[x] != x)
            x = parent[x] = parent[parent[x]];
        return x;
    };
    for (const auto& f : m.faces)
    {
        parent[find(f[1])] = find(f[0]);
        parent[find(f[2])] = find(f[0]);
    }
    std::map<std::size_t, TriangleMesh> parts;
    std::map<std::size_t, std::map<std::uint32_t, std::uint32_t>> remap;
    std::vector<std::size_t> order;
    for (const auto& f : m.faces)
    {
        const std::size_t root = find(f[0]);
        if (!parts.count(root))
            order.push_back(root);
        auto& part = parts[root];
        auto& map = remap[root];
        std::array<std::uint32_t, 3> g{};
        for (int k = 0; k < 3; ++k)
        {
            auto it = map.find(f[k]);
            if (it == map.end())
            {
                it = map.emplace(f[k], static_cast<std::uint32_t>(part.vertices.size())).first;
                part.vertices.push_back(m.vertices[f[k]]);
            }
            g[k] = it->second;
        }
        part.faces.push_back(g);
    }
    std::vector<TriangleMesh> out;
    for (auto r : order)
        out.push_back(parts[r]);
    return out;
}

/// Concatenates meshes, merging vertices with identical coordinates.
TriangleMesh mergeByPosition(const std::vector<const TriangleMesh*>& meshes)
{
    TriangleMesh out;
    std::map<std::array<double, 3>, std::uint32_t> index;
    for (const auto* m : meshes)
        for (const auto& f : m->faces)
        {
            std::array<std::uint32_t, 3> g{};
            for (int k = 0; k < 3; ++k)
            {
                const Vec3& v = m->vertices[f[k]];
                const auto [it, inserted] =
                    index.emplace(std::array<double, 3>{v.x(), v.y(), v.z()},
                                  static_cast<std::uint32_t>(out.vertices.size()));
                if (inserted)
                    out.vertices.push_back(v);
                g[k] = it->second;
            }
            out.faces.push_back(g);
        }
    return out;
}

// ---- fixtures from the committed deck ------------------------------------------------------

std::string readText(const std::string& path)
{
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

const std::string kDeckPath = std::string(STALKDEM_SOURCE_DIR) + "/runs/geometry/fixtures.toml";

const std::vector<FixtureSet>& deckFixtures()
{
    static const std::vector<FixtureSet> sets = stalkdem::deck::loadGeometryDeck(kDeckPath);
    return sets;
}

const TriangleMesh& part(const std::string& file)
{
    for (const auto& s : deckFixtures())
        for (const auto& p : s.parts)
            if (p.file == file)
                return p.mesh;
    throw std::runtime_error("no part " + file);
}

void expectClosedSolid(const TriangleMesh& m, std::size_t want_components, long want_euler)
{
    const Topology t = topology(m);
    EXPECT_TRUE(t.closed()) << m.name << ": boundary " << t.boundary_edges << ", overused "
                            << t.overused_edges << ", misoriented " << t.misoriented
                            << ", degenerate " << t.degenerate_faces;
    EXPECT_EQ(t.components, want_components) << m.name;
    EXPECT_EQ(t.euler(), want_euler) << m.name;
    EXPECT_GT(signedVolume(m), 0.0) << m.name << ": normals must point out";
}

} // namespace

// ---- STL writer ----------------------------------------------------------------------------

TEST(StlWrite, ExactBytesInMillimetres)
{
    // A tetrahedron with edges 1, 2, 3 mm on the axes, one coordinate -0.0 (must print "0").
    TriangleMesh m;
    m.name = "tet piece";
    m.vertices = {Vec3(-0.0, 0, 0), Vec3(1e-3, 0, 0), Vec3(0, 2e-3, 0), Vec3(0, 0, 3e-3)};
    m.faces = {{0, 2, 1}, {0, 1, 3}};
    const std::string file = ::testing::TempDir() + "/stalkdem_tet.stl";
    stalkdem::mesh::writeStl(m, file, 1e-3);
    // Normals by hand: (0,2,0)x(1,0,0) = (0,0,-2) -> (0,0,-1); (1,0,0)x(0,0,3) = (0,-3,0).
    const std::string want = "solid tet_piece\n"
                             "  facet normal 0 0 -1\n"
                             "    outer loop\n"
                             "      vertex 0 0 0\n"
                             "      vertex 0 2 0\n"
                             "      vertex 1 0 0\n"
                             "    endloop\n"
                             "  endfacet\n"
                             "  facet normal 0 -1 0\n"
                             "    outer loop\n"
                             "      vertex 0 0 0\n"
                             "      vertex 1 0 0\n"
                             "      vertex 0 0 3\n"
                             "    endloop\n"
                             "  endfacet\n"
                             "endsolid tet_piece\n";
    EXPECT_EQ(readText(file), want);
    stalkdem::mesh::writeStl(m, file, 1.0); // metres: 1e-3 prints as 0.001
    EXPECT_NE(readText(file).find("      vertex 0.001 0 0\n"), std::string::npos);
}

TEST(StlWrite, UnwritableFileIsAnInputError)
{
    TriangleMesh m;
    m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    m.faces = {{0, 1, 2}};
    EXPECT_THROW(stalkdem::mesh::writeStl(m, "/nonexistent-dir/x.stl", 1e-3), InputError);
}

TEST(StlWrite, FixtureFileMatchesMeshAndIsDeterministic)
{
    // Parse the written text here: facet count, corners = mesh vertices in mm to the 9 written
    // digits (relative 1e-8 with margin), normals of unit length along the corners' cross
    // product (1e-6), and a second write gives the same bytes.
    const TriangleMesh& m = part("crusher_hammers.stl");
    const std::string file = ::testing::TempDir() + "/stalkdem_hammers.stl";
    stalkdem::mesh::writeStl(m, file, 1e-3);
    const std::string first = readText(file);
    stalkdem::mesh::writeStl(m, file, 1e-3);
    EXPECT_EQ(readText(file), first);
    std::istringstream in(first);
    std::string word, name;
    in >> word >> name;
    ASSERT_EQ(word, "solid");
    EXPECT_EQ(name, m.name);
    std::size_t f = 0;
    double worst_vertex = 0, worst_normal = 0;
    while (in >> word && word == "facet")
    {
        Vec3 n, v[3];
        in >> word >> n.x() >> n.y() >> n.z() >> word >> word;
        for (auto& c : v)
            in >> word >> c.x() >> c.y() >> c.z();
        in >> word >> word;
        ASSERT_LT(f, m.faces.size());
        for (int k = 0; k < 3; ++k)
        {
            const Vec3 want = m.vertices[m.faces[f][k]] / kMm;
            worst_vertex =
                std::max(worst_vertex, (v[k] - want).norm() / std::max(1.0, want.norm()));
        }
        const Vec3 cross = (v[1] - v[0]).cross(v[2] - v[0]).normalized();
        worst_normal = std::max(worst_normal, (n - cross).norm());
        ++f;
    }
    EXPECT_EQ(word, "endsolid");
    EXPECT_EQ(f, m.faces.size());
    EXPECT_LT(worst_vertex, 1e-8);
    EXPECT_LT(worst_normal, 1e-6);
}

TEST(StlWrite, CommittedFilesReadBackThroughTheReader)
{
    // Every committed runs/geometry/*.stl read with the project's reader (unit mm): nothing
    // dropped, the same faces with the same corners (to the 9 written digits), and the closed
    // parts still closed after the reader merged the corners by position.
    for (const auto& set : deckFixtures())
        for (const FixturePart& p : set.parts)
        {
            stalkdem::mesh::StlOptions opt;
            opt.scale = 1e-3;
            stalkdem::mesh::StlReadReport report;
            const TriangleMesh m = stalkdem::mesh::readStl(
                std::string(STALKDEM_SOURCE_DIR) + "/runs/geometry/" + p.file, opt, &report);
            EXPECT_EQ(report.degenerate_dropped, 0u) << p.file;
            ASSERT_EQ(m.faces.size(), p.mesh.faces.size()) << p.file;
            EXPECT_EQ(m.vertices.size(), p.mesh.vertices.size()) << p.file;
            double worst = 0;
            for (std::size_t f = 0; f < m.faces.size(); ++f)
                for (int k = 0; k < 3; ++k)
                    worst = std::max(
                        worst,
                        (m.vertices[m.faces[f][k]] - p.mesh.vertices[p.mesh.faces[f][k]]).norm());
            EXPECT_LT(worst, 1e-9) << p.file; // 9 digits of <= 600 mm: < 1e-6 mm
            if (p.closed)
            {
                EXPECT_TRUE(topology(m).closed()) << p.file;
            }
        }
}

// ---- mass properties -----------------------------------------------------------------------

namespace
{

TriangleMesh boxMesh(const Vec3& lo, const Vec3& hi)
{
    // Written out by hand: 8 corners (bit 0 = x, 1 = y, 2 = z), two triangles per face,
    // counter-clockwise seen from outside.
    TriangleMesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                                i & 4 ? hi.z() : lo.z());
    m.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
               {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    return m;
}

} // namespace

TEST(MassProperties, BoxAgainstTextbookValues)
{
    // Box a x b x c: m = rho a b c, I_xx = m (b^2 + c^2)/12 about its centre, no products.
    const double a = 0.1, b = 0.2, c = 0.3, rho = 1000;
    const Vec3 lo(1.0, 2.0, 3.0);
    TriangleMesh m = boxMesh(lo, lo + Vec3(a, b, c));
    ASSERT_TRUE(topology(m).closed());
    const auto mp = stalkdem::mesh::massProperties(m, rho);
    const double mass = rho * a * b * c;
    EXPECT_NEAR(mp.volume, a * b * c, 1e-14);
    EXPECT_NEAR(mp.mass, mass, 1e-10);
    EXPECT_LT((mp.centroid - (lo + 0.5 * Vec3(a, b, c))).norm(), 1e-12);
    const Eigen::Matrix3d want =
        Eigen::Vector3d(mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12,
                        mass * (a * a + b * b) / 12)
            .asDiagonal();
    EXPECT_LT((mp.inertia - want).norm(), 1e-12);
    // Rotated: I' = R I R^T. Moment about a line through a corner along z: I_zz + m d^2.
    const Eigen::Matrix3d rot =
        Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    TriangleMesh r = m;
    for (auto& v : r.vertices)
        v = rot * v;
    const auto mr = stalkdem::mesh::massProperties(r, rho);
    EXPECT_LT((mr.inertia - rot * want * rot.transpose()).norm(), 1e-12);
    const double d2 = 0.25 * (a * a + b * b);
    EXPECT_NEAR(mp.momentAbout(lo, Vec3(0, 0, 2)), want(2, 2) + mass * d2, 1e-12);
    // Inward normals: negative volume.
    for (auto& f : m.faces)
        std::swap(f[1], f[2]);
    EXPECT_NEAR(stalkdem::mesh::massProperties(m, rho).volume, -a * b * c, 1e-14);
}

TEST(MassProperties, UnitTetrahedronIntegrals)
{
    // Tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1): V = 1/6, centroid 1/4 (1,1,1);
    // integral of x^2 = 1/60, of x y = 1/120 (Dirichlet integrals), so about the origin
    // I_xx = 2/60, I_xy = -1/120; about the centroid subtract m (|d|^2 E - d d^T).
    TriangleMesh m;
    m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    const auto mp = stalkdem::mesh::massProperties(m, 1.0);
    EXPECT_NEAR(mp.volume, 1.0 / 6, 1e-15);
    EXPECT_LT((mp.centroid - Vec3::Constant(0.25)).norm(), 1e-15);
    Eigen::Matrix3d origin;
    origin << 2.0 / 60, -1.0 / 120, -1.0 / 120, -1.0 / 120, 2.0 / 60, -1.0 / 120, -1.0 / 120,
        -1.0 / 120, 2.0 / 60;
    const Vec3 d = Vec3::Constant(0.25);
    const Eigen::Matrix3d centre =
        origin - (1.0 / 6) * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    EXPECT_LT((mp.inertia - centre).norm(), 1e-15);
    EXPECT_LT((mp.inertiaAbout(Vec3::Zero()) - origin).norm(), 1e-15);
}

TEST(MassProperties, OpenSurfaceIsRejected)
{
    TriangleMesh m;
    m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    m.faces = {{0, 1, 2}};
    EXPECT_THROW(stalkdem::mesh::massProperties(m), std::invalid_argument);
}

// ---- fixtures ------------------------------------------------------------------------------

TEST(Fixtures, DeckValuesEqualTheGeneratorDefaults)
{
    // runs/geometry/fixtures.toml writes every default out; the meshes must agree, so the
    // README's one table of values describes both. Same faces; vertices to 1e-15 m, because
    // the deck's "140 mm" is 140 * 1e-3, which may differ from the literal 0.140 by an ulp.
    const auto& sets = deckFixtures();
    ASSERT_EQ(sets.size(), 4u);
    const std::vector<FixtureSet> defaults{
        stalkdem::mesh::impactTester({}), stalkdem::mesh::bending({}),
        stalkdem::mesh::compression({}), stalkdem::mesh::crusher({})};
    for (std::size_t s = 0; s < sets.size(); ++s)
    {
        ASSERT_EQ(sets[s].parts.size(), defaults[s].parts.size()) << sets[s].name;
        for (std::size_t p = 0; p < sets[s].parts.size(); ++p)
        {
            EXPECT_EQ(sets[s].parts[p].mesh.faces, defaults[s].parts[p].mesh.faces);
            const auto& va = sets[s].parts[p].mesh.vertices;
            const auto& vb = defaults[s].parts[p].mesh.vertices;
            ASSERT_EQ(va.size(), vb.size()) << sets[s].parts[p].file;
            double worst = 0;
            for (std::size_t i = 0; i < va.size(); ++i)
                worst = std::max(worst, (va[i] - vb[i]).norm());
            EXPECT_LT(worst, 1e-15) << sets[s].parts[p].file;
        }
    }
}

TEST(Fixtures, BendingSpanAndRods)
{
    const int n = 48;
    const double r = 5 * kMm, length = 80 * kMm; // assumed rod diameter 10 mm, length 80 mm
    const TriangleMesh& left = part("bending_support_left.stl");
    const TriangleMesh& right = part("bending_support_right.stl");
    const TriangleMesh& press = part("bending_press.stl");
    for (const TriangleMesh* m : {&left, &right, &press})
    {
        expectClosedSolid(*m, 1, 2);
        const double v = signedVolume(*m);
        EXPECT_NEAR(v, polygonArea(r, n) * length, 1e-12 * v) << m->name;
        // Faceting: the inscribed polygon loses (2 pi/n)^2/6 of the circle's area to leading
        // order (0.29 % for n = 48).
        const double exact = kPi * r * r * length;
        EXPECT_LT(exact - v, 1.01 * std::pow(2 * kPi / n, 2) / 6 * exact) << m->name;
        EXPECT_GT(exact - v, 0.0);
        const auto [lo, hi] = bounds(*m);
        EXPECT_NEAR(hi.y() - lo.y(), length, 1e-15);
        EXPECT_NEAR(hi.z() - lo.z(), 2 * r, 1e-15);
    }
    // Paper: the span of the bending fixture was 60 mm, between the support axes.
    const Vec3 cl = volumeCentroid(left), cr = volumeCentroid(right), cp = volumeCentroid(press);
    EXPECT_NEAR(cr.x() - cl.x(), 60 * kMm, 1e-12);
    EXPECT_NEAR(cl.z(), cr.z(), 1e-15);
    EXPECT_NEAR(cp.x(), 0.5 * (cl.x() + cr.x()), 1e-12); // pressing rod in the middle
    EXPECT_NEAR(bounds(left).second.z(), 0.0, 1e-15);    // the stalk rests on z = 0
    EXPECT_NEAR(bounds(right).second.z(), 0.0, 1e-15);
    EXPECT_NEAR(bounds(press).first.z(), 22 * kMm, 1e-15); // press_bottom (assumed)
    // Every normal of a rod is perpendicular to y (side) or along +-y (caps).
    for (const auto& f : press.faces)
    {
        const Vec3 nrm = faceNormal(press, f);
        EXPECT_TRUE(std::abs(nrm.y()) < 1e-12 || std::abs(std::abs(nrm.y()) - 1) < 1e-12);
    }
}

TEST(Fixtures, CompressionPlates)
{
    const TriangleMesh& lower = part("compression_lower.stl");
    const TriangleMesh& upper = part("compression_upper.stl");
    for (const TriangleMesh* m : {&lower, &upper})
    {
        expectClosedSolid(*m, 1, 2);
        EXPECT_NEAR(signedVolume(*m), 100 * 100 * 10 * 1e-9, 1e-18) << m->name;
    }
    EXPECT_NEAR(bounds(lower).second.z(), 0.0, 1e-15);
    EXPECT_NEAR(bounds(upper).first.z() - bounds(lower).second.z(), 25 * kMm, 1e-15);
}

TEST(Fixtures, ImpactHammerGeometryAndMassProperties)
{
    const TriangleMesh& h = part("impact_tester_hammer.stl");
    expectClosedSolid(h, 1, 2);
    // Head 80 x 40 x 50 mm below an arm 25 x 12 mm from 15 mm above the pivot (z = 445 mm)
    // down to the head's top 380 mm below it (assumed dimensions).
    const double pz = 445 * kMm;
    const double head_v = 80 * 40 * 50 * 1e-9, arm_v = 25 * 12 * 395 * 1e-9;
    const double head_z = pz - 380 * kMm - 25 * kMm, arm_z = pz + 15 * kMm - 0.5 * 395 * kMm;
    EXPECT_NEAR(signedVolume(h), head_v + arm_v, 1e-12 * (head_v + arm_v));
    // Composite body: centroid and moment about the pivot axis (x) from the two boxes,
    // I_x(box) = m (b_y^2 + b_z^2)/12 + m d^2.
    const double rho = 7850, mh = rho * head_v, ma = rho * arm_v;
    const double zc = (mh * head_z + ma * arm_z) / (mh + ma);
    const double ix = mh * ((40e-3 * 40e-3 + 50e-3 * 50e-3) / 12 + std::pow(head_z - pz, 2)) +
                      ma * ((12e-3 * 12e-3 + 395e-3 * 395e-3) / 12 + std::pow(arm_z - pz, 2));
    const auto mp = stalkdem::mesh::massProperties(h, rho);
    EXPECT_NEAR(mp.mass, mh + ma, 1e-9);
    EXPECT_LT((mp.centroid - Vec3(0, 0, zc)).norm(), 1e-12);
    EXPECT_NEAR(mp.momentAbout(Vec3(0, 0, pz), Vec3::UnitX()), ix, 1e-9 * ix);
    // Impact face: the +y face of the head at y = 20 mm, 80 x 50 mm, centred at the derived
    // face centre (head centre height 40 mm above the clamp top).
    double area = 0;
    Vec3 centre = Vec3::Zero();
    for (const auto& f : h.faces)
    {
        const Vec3 n = faceNormal(h, f);
        const Vec3 c = (h.vertices[f[0]] + h.vertices[f[1]] + h.vertices[f[2]]) / 3.0;
        if (n.y() > 1 - 1e-12 && std::abs(c.y() - 20 * kMm) < 1e-12)
        {
            area += faceArea(h, f);
            centre += faceArea(h, f) * c;
        }
    }
    EXPECT_NEAR(area, 80 * 50 * 1e-6, 1e-15);
    centre /= area;
    const auto layout = stalkdem::mesh::impactHammerLayout({});
    EXPECT_LT((centre - Vec3(0, 20 * kMm, 40 * kMm)).norm(), 1e-12);
    EXPECT_LT((layout.face_centre - centre).norm(), 1e-12);
    EXPECT_NEAR(bounds(h).second.y(), 20 * kMm, 1e-15);
}

TEST(Fixtures, ImpactClampWithBore)
{
    const TriangleMesh& c = part("impact_tester_clamp.stl");
    // Block and baseplate: two closed spheres (Euler characteristic 2 each).
    expectClosedSolid(c, 2, 4);
    const double block = 60 * 60 * 40 * 1e-9, base = 200 * 200 * 15 * 1e-9;
    const double bore = polygonArea(12 * kMm, 48) * 30 * kMm;
    EXPECT_NEAR(signedVolume(c), block + base - bore, 1e-12);
    // Bore: corners on the circle of 12 mm radius about the z axis at z = 0 and z = -30 mm;
    // a corner inside the circle only on or below the bore's floor z = -30 mm.
    int on_circle = 0;
    for (const auto& v : c.vertices)
    {
        const double rho = std::hypot(v.x(), v.y());
        on_circle += std::abs(rho - 12 * kMm) < 1e-12;
        if (rho < 12 * kMm - 1e-12)
        {
            EXPECT_LT(v.z(), -30 * kMm + 1e-15);
        }
    }
    EXPECT_EQ(on_circle, 2 * 48);
    EXPECT_NEAR(bounds(c).second.z(), 0.0, 1e-15);
}

TEST(Fixtures, CrusherRotorPinsAndHammers)
{
    // Assumed layout (runs/geometry/README.md): rotor |y| <= 145 mm, 5 discs 400 x 10 mm,
    // shaft 60 mm, 4 pins of 20 mm on a 350 mm circle at 0, 90, 180, 270 deg, one hammer
    // 140 x 50 x 8 mm with a 22 mm hole 25 mm from its inner end per pin and gap.
    const TriangleMesh& rotor = part("crusher_rotor.stl");
    expectClosedSolid(rotor, 1, 2);
    const int n = 48;
    const double disc_pitch = (290 - 10) / 4.0 * kMm;
    const double v_rotor = polygonArea(200 * kMm, n) * 5 * 10 * kMm +
                           polygonArea(30 * kMm, n) * 4 * (disc_pitch - 10 * kMm);
    EXPECT_NEAR(signedVolume(rotor), v_rotor, 1e-12 * v_rotor);
    EXPECT_NEAR(bounds(rotor).second.y(), 145 * kMm, 1e-15);

    const TriangleMesh& pins = part("crusher_pins.stl");
    const auto pin_parts = components(pins);
    ASSERT_EQ(pin_parts.size(), 16u);
    for (const auto& p : pin_parts)
    {
        expectClosedSolid(p, 1, 2);
        const Vec3 c = volumeCentroid(p);
        EXPECT_NEAR(std::hypot(c.x(), c.z()), 175 * kMm, 1e-12);
        const double angle = std::atan2(c.z(), c.x());
        EXPECT_NEAR(std::remainder(angle, kPi / 2), 0.0, 1e-12);
        EXPECT_NEAR(signedVolume(p), polygonArea(10 * kMm, 16) * (disc_pitch - 10 * kMm), 1e-15);
    }

    // Single hammer in its frame: a plate with a through hole (genus 1: Euler characteristic 0).
    const TriangleMesh& one = part("crusher_hammer.stl");
    expectClosedSolid(one, 1, 0);
    const double v_hammer = (140 * 50 - 0) * 8 * 1e-9 - polygonArea(11 * kMm, 16) * 8 * kMm;
    EXPECT_NEAR(signedVolume(one), v_hammer, 1e-12 * v_hammer);
    const auto [lo, hi] = bounds(one);
    EXPECT_LT((lo - Vec3(-25, -4, -25) * kMm).norm(), 1e-15);
    EXPECT_LT((hi - Vec3(115, 4, 25) * kMm).norm(), 1e-15);
    for (const auto& v : one.vertices) // no corner inside the pin hole about the y axis
        EXPECT_GT(std::hypot(v.x(), v.z()), 11 * kMm - 1e-15);

    // Every hammer at its place: 16 copies of the single hammer, tips inside the chamber,
    // inner ends clear of the shaft, each within one gap between discs (y), on a pin.
    const TriangleMesh& all = part("crusher_hammers.stl");
    const auto hammers = components(all);
    ASSERT_EQ(hammers.size(), 16u);
    double max_radius = 0;
    for (const auto& h : hammers)
    {
        expectClosedSolid(h, 1, 0);
        EXPECT_NEAR(signedVolume(h), v_hammer, 1e-9 * v_hammer);
        double rmin = 1, rmax = 0;
        for (const auto& v : h.vertices)
        {
            rmin = std::min(rmin, std::hypot(v.x(), v.z()));
            rmax = std::max(rmax, std::hypot(v.x(), v.z()));
        }
        max_radius = std::max(max_radius, rmax);
        EXPECT_GT(rmin, 30 * kMm);
        const auto [hl, hh] = bounds(h);
        const int gap = static_cast<int>(std::floor((hl.y() + 145 * kMm) / disc_pitch));
        const double gap_lo = -145 * kMm + gap * disc_pitch + 10 * kMm;
        EXPECT_GE(hl.y(), gap_lo - 1e-15);
        EXPECT_LE(hh.y(), gap_lo + disc_pitch - 10 * kMm + 1e-15);
    }
    // Tip corners: sqrt((175 + 140 - 25)^2 + 25^2) mm, inside the 300 mm chamber radius.
    EXPECT_NEAR(max_radius, std::hypot(290.0, 25.0) * kMm, 1e-12);
    EXPECT_LT(max_radius, 300 * kMm);
    const auto layout = stalkdem::mesh::crusherLayout({});
    EXPECT_NEAR(layout.hammer_tip_radius, 290 * kMm, 1e-15);
    ASSERT_EQ(layout.pin_angles.size(), 4u);
}

TEST(Fixtures, CrusherChamberShellNormalsInward)
{
    // Chamber + inlet + outlet: one surface whose only open edges are the chute's top rim
    // (z = 600 mm) and the outlet's end rim (z = -500 mm). Capping those rims gives a closed
    // surface whose signed volume is minus the enclosed space (normals point inward, where
    // the particles are); its size is the cylinder (radius 300 mm, width 300 mm) plus the
    // chute and duct over |x| < 100 mm above and below the circle.
    const TriangleMesh& chamber = part("crusher_chamber.stl");
    const TriangleMesh& inlet = part("crusher_inlet.stl");
    const TriangleMesh& outlet = part("crusher_outlet.stl");
    TriangleMesh shell = mergeByPosition({&chamber, &inlet, &outlet});
    const Topology t = topology(shell);
    EXPECT_EQ(t.overused_edges, 0u);
    EXPECT_EQ(t.misoriented, 0u);
    EXPECT_EQ(t.degenerate_faces, 0u);
    EXPECT_EQ(t.components, 1u);
    // Rim edges: directed edges without a twin.
    std::set<std::pair<std::uint32_t, std::uint32_t>> directed;
    for (const auto& f : shell.faces)
        for (int k = 0; k < 3; ++k)
            directed.insert({f[k], f[(k + 1) % 3]});
    std::vector<std::pair<std::uint32_t, std::uint32_t>> rim;
    for (const auto& e : directed)
        if (!directed.count({e.second, e.first}))
            rim.push_back(e);
    EXPECT_EQ(rim.size(), t.boundary_edges);
    for (const auto& e : rim)
    {
        const double z = shell.vertices[e.first].z();
        EXPECT_TRUE(std::abs(z - 600 * kMm) < 1e-15 || std::abs(z + 500 * kMm) < 1e-15) << z;
        EXPECT_EQ(z, shell.vertices[e.second].z());
    }
    // Cap each rim with a fan from its centre using the reversed rim edges.
    const auto top = static_cast<std::uint32_t>(shell.vertices.size());
    shell.vertices.emplace_back(0, 0, 600 * kMm);
    shell.vertices.emplace_back(0, 0, -500 * kMm);
    for (const auto& e : rim)
        shell.faces.push_back({e.second, e.first, shell.vertices[e.first].z() > 0 ? top : top + 1});
    EXPECT_TRUE(topology(shell).closed());
    const double r = 300 * kMm, w = 300 * kMm, x0 = 100 * kMm;
    auto circle_integral = [&](double x) // integral of sqrt(r^2 - x^2)
    { return 0.5 * (x * std::sqrt(r * r - x * x) + r * r * std::asin(x / r)); };
    const double under_arc = circle_integral(x0) - circle_integral(-x0);
    const double v_want =
        w * (kPi * r * r + (2 * x0 * 600 * kMm - under_arc) + (2 * x0 * 500 * kMm - under_arc));
    const double v = signedVolume(shell);
    EXPECT_LT(v, 0.0) << "normals must point into the chamber";
    // Faceting of the 64-gon: (2 pi/64)^2/6 = 0.16 % of the circle, less of the total.
    EXPECT_NEAR(-v, v_want, 2e-3 * v_want);
    // The cylindrical wall faces the axis; the end walls face y = 0.
    for (const auto& f : chamber.faces)
    {
        const Vec3 n = faceNormal(chamber, f);
        const Vec3 c =
            (chamber.vertices[f[0]] + chamber.vertices[f[1]] + chamber.vertices[f[2]]) / 3.0;
        if (std::abs(n.y()) < 1e-12)
        {
            EXPECT_LT(n.dot(Vec3(c.x(), 0, c.z()).normalized()), -0.99);
        }
        else
        {
            EXPECT_NEAR(n.y() * c.y(), -std::abs(c.y()), 1e-12);
        }
    }
}

TEST(Fixtures, CrusherLidClosesTheChuteAboveTheHammers)
{
    // The lid (assumed z = 320 mm) spans the chute from wall to wall: its area is the chute's
    // 200 x 300 mm section, its corners lie on the chute walls, and it faces down into the
    // chute. It sits above the chamber top (300 mm) and the hammer tip corners (291.1 mm),
    // below the chute's top (600 mm).
    const TriangleMesh& lid = part("crusher_inlet_lid.stl");
    const TriangleMesh& inlet = part("crusher_inlet.stl");
    double area = 0;
    for (const auto& f : lid.faces)
    {
        EXPECT_LT((faceNormal(lid, f) - Vec3(0, 0, -1)).norm(), 1e-15);
        area += faceArea(lid, f);
    }
    EXPECT_NEAR(area, 200 * 300 * 1e-6, 1e-15);
    const auto [lo, hi] = bounds(lid);
    const auto [ilo, ihi] = bounds(inlet);
    EXPECT_EQ(lo.z(), 320 * kMm);
    EXPECT_EQ(hi.z(), 320 * kMm);
    EXPECT_EQ(lo.x(), ilo.x());
    EXPECT_EQ(hi.x(), ihi.x());
    EXPECT_EQ(lo.y(), ilo.y());
    EXPECT_EQ(hi.y(), ihi.y());
    EXPECT_GT(lo.z(), stalkdem::mesh::crusherLayout({}).hammer_corner_radius);
    EXPECT_GT(lo.z(), 300 * kMm);
    EXPECT_LT(hi.z(), ihi.z());
}

TEST(Fixtures, GeneratorsAreDeterministic)
{
    const auto a = stalkdem::mesh::crusher({});
    const auto b = stalkdem::mesh::crusher({});
    ASSERT_EQ(a.parts.size(), b.parts.size());
    for (std::size_t i = 0; i < a.parts.size(); ++i)
    {
        EXPECT_EQ(a.parts[i].mesh.vertices, b.parts[i].mesh.vertices);
        EXPECT_EQ(a.parts[i].mesh.faces, b.parts[i].mesh.faces);
    }
    EXPECT_EQ(a.notes, b.notes);
}

TEST(Fixtures, OtherSegmentCountsStayClosed)
{
    // Odd and small counts, an offset pin phase and two hammers per gap.
    stalkdem::mesh::BendingParams bp;
    bp.segments = 9;
    for (const auto& p : stalkdem::mesh::bending(bp).parts)
        expectClosedSolid(p.mesh, 1, 2);
    stalkdem::mesh::ImpactTesterParams ip;
    ip.segments = 13;
    expectClosedSolid(stalkdem::mesh::impactTester(ip).parts[1].mesh, 2, 4);
    stalkdem::mesh::CrusherParams cp;
    cp.hole_segments = 7;
    cp.pin_phase = 0.3;
    cp.hammers_per_gap = 2;
    cp.chamber_segments = 17;
    cp.inlet_x_min = -250 * kMm;
    cp.inlet_x_max = 20 * kMm;
    const auto set = stalkdem::mesh::crusher(cp);
    for (const auto& p : set.parts)
    {
        if (p.closed)
        {
            EXPECT_TRUE(topology(p.mesh).closed()) << p.file;
        }
    }
    EXPECT_EQ(components(set.parts[3].mesh).size(), 32u); // 4 pins x 4 gaps x 2
    const TriangleMesh shell =
        mergeByPosition({&set.parts[4].mesh, &set.parts[5].mesh, &set.parts[6].mesh});
    const Topology t = topology(shell);
    EXPECT_EQ(t.overused_edges + t.misoriented + t.degenerate_faces, 0u);
}

// ---- geometry deck -------------------------------------------------------------------------

namespace
{

/// The committed deck with the NTH line matching `prefix` replaced by `text` (or `text`
/// inserted after it); returns the 1-based line of the changed line.
std::pair<std::string, int> edited(const std::string& prefix, const std::string& text,
                                   bool insert_after)
{
    std::istringstream in(readText(kDeckPath));
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);)
        lines.push_back(l);
    for (std::size_t i = 0; i < lines.size(); ++i)
        if (lines[i].rfind(prefix, 0) == 0)
        {
            std::size_t at = i;
            if (insert_after)
                lines.insert(lines.begin() + static_cast<long>(++at), text);
            else
                lines[i] = text;
            std::string out;
            for (const auto& l : lines)
                out += l + "\n";
            return {out, static_cast<int>(at) + 1};
        }
    throw std::runtime_error("no line starts with " + prefix);
}

std::string errorOf(const std::string& text, const std::vector<std::string>& only = {})
{
    try
    {
        stalkdem::deck::parseGeometryDeck(text, "geo.toml", only);
    }
    catch (const InputError& e)
    {
        return e.what();
    }
    return "(no error)";
}

} // namespace

TEST(GeometryDeck, ErrorsNameFileLineAndKey)
{
    struct Case
    {
        std::string prefix, text;
        bool insert;
        std::string key;
    };
    const std::vector<Case> cases{
        {"span = ", "spn = \"60 mm\"", true, "bending.spn"},
        {"span = ", "span = \"-60 mm\"", false, "bending.span"},
        {"span = ", "span = \"60 furlongs\"", false, "bending.span"},
        {"disc_count = ", "disc_count = 4.5", false, "crusher.disc_count"},
        {"hammer_length = ", "hammer_length = \"200 mm\"", false, "crusher.hammer_length"},
        {"hole_diameter = ", "hole_diameter = \"18 mm\"", false, "crusher.hole_diameter"},
        {"bore_depth = ", "bore_depth = \"50 mm\"", false, "impact_tester.bore_depth"},
        {"pivot = ", "pivot = [\"0 mm\", \"0 mm\", \"100 mm\"]", false, "impact_tester.pivot"},
        {"inlet_x_max = ", "inlet_x_max = \"300 mm\"", false, "crusher.inlet_x_max"},
        {"inlet_lid_z = ", "inlet_lid_z = \"290 mm\"", false, "crusher.inlet_lid_z"},
        {"inlet_lid_z = ", "inlet_lid_z = \"610 mm\"", false, "crusher.inlet_lid_z"},
        {"[bending]", "[bendin]", false, "bendin"},
    };
    for (const auto& c : cases)
    {
        const auto [text, line] = edited(c.prefix, c.text, c.insert);
        const std::string want = "geo.toml:" + std::to_string(line) + ": key '" + c.key + "'";
        EXPECT_NE(errorOf(text).find(want), std::string::npos)
            << "want \"" << want << "\", got: " << errorOf(text);
    }
    // Syntax errors name the line too.
    const auto [bad, line] = edited("gap = ", "gap = = 1", false);
    EXPECT_NE(errorOf(bad).find("geo.toml:" + std::to_string(line) + ":"), std::string::npos)
        << errorOf(bad);
    EXPECT_NE(errorOf("title = \"x\"\n").find("lists no fixture"), std::string::npos);
    EXPECT_NE(errorOf(readText(kDeckPath), {"crushr"}).find("--only crushr"), std::string::npos);
}

TEST(GeometryDeck, OnlySelectsFixturesAndDefaultsFillGaps)
{
    const auto sets = stalkdem::deck::parseGeometryDeck(readText(kDeckPath), "geo.toml",
                                                        {"bending", "compression"});
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[0].name, "bending");
    EXPECT_EQ(sets[1].name, "compression");
    // An empty table takes every default; a bare number is metres.
    const auto d = stalkdem::deck::parseGeometryDeck("[bending]\nspan = 0.08\n", "g.toml");
    ASSERT_EQ(d.size(), 1u);
    const Vec3 cl = volumeCentroid(d[0].parts[0].mesh), cr = volumeCentroid(d[0].parts[1].mesh);
    EXPECT_NEAR(cr.x() - cl.x(), 0.08, 1e-12);
}
