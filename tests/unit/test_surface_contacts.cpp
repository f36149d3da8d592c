// Which contacts a sphere gets with a triangulated surface (mesh_io/surface_contacts.hpp):
// one on a flat surface wherever it sits (face, shared edge, shared vertex), two in a concave
// crease, one on a convex edge; the contact point and normal are those of the continuous
// surface.

#include "mesh_io/surface_contacts.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

namespace
{

using stalkdem::Vec3;
using stalkdem::mesh::MeshTopology;
using stalkdem::mesh::SurfaceContact;
using stalkdem::mesh::TriangleMesh;

/// n x n unit squares in z = 0, each split along a diagonal; alternate diagonals give vertices
/// shared by 4, 6 or 8 triangles. `fan` puts 8 triangles around the centre vertex.
TriangleMesh grid(int n, bool alternate)
{
    TriangleMesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i)
            m.vertices.emplace_back(i, j, 0.0);
    auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
        {
            const auto a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
            if (alternate && (i + j) % 2)
            {
                m.faces.push_back({a, b, d});
                m.faces.push_back({b, c, d});
            }
            else
            {
                m.faces.push_back({a, b, c});
                m.faces.push_back({a, c, d});
            }
        }
    return m;
}

std::vector<SurfaceContact> contacts(const TriangleMesh& m, const Vec3& centre, double r)
{
    const MeshTopology topo(m);
    std::vector<std::uint32_t> all(m.faces.size());
    std::iota(all.begin(), all.end(), 0u);
    stalkdem::mesh::SurfaceScratch scratch;
    std::vector<SurfaceContact> out;
    findSurfaceContacts(m, topo, centre, r, all, scratch, out);
    return out;
}

TEST(SurfaceContacts, FlatSurfaceGivesOneContactEverywhere)
{
    for (bool alternate : {false, true})
    {
        const TriangleMesh m = grid(4, alternate);
        const double r = 0.3, h = 0.29;
        // interior of a face, a shared edge (axis-parallel and diagonal), a vertex shared by
        // 4 / 6 / 8 triangles, and a sweep across the grid in small steps
        std::vector<Vec3> points = {{1.3, 1.6, h}, {2.0, 1.4, h}, {1.5, 1.5, h},
                                    {2.0, 2.0, h}, {1.0, 2.0, h}, {1.0, 1.0, h}};
        for (int k = 0; k <= 400; ++k)
            points.emplace_back(0.5 + 0.0075 * k, 0.7 + 0.0061 * k, h);
        for (const Vec3& p : points)
        {
            const auto c = contacts(m, p, r);
            ASSERT_EQ(c.size(), 1u) << "at " << p.transpose() << " alternate " << alternate;
            EXPECT_NEAR(c[0].distance, h, 1e-12);
            EXPECT_NEAR(c[0].normal.z(), -1.0, 1e-12);
            EXPECT_NEAR(c[0].point.x(), p.x(), 1e-12);
            EXPECT_NEAR(c[0].point.y(), p.y(), 1e-12);
        }
    }
}

TEST(SurfaceContacts, ConcaveCreaseGivesTwoConvexEdgeOne)
{
    // Two unit squares folded 90 degrees along x = 0: floor (z = 0, x > 0) and wall (x = 0).
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {0, 1, 1}};
    m.faces = {{0, 1, 2}, {0, 2, 3}, {0, 3, 5}, {0, 5, 4}};
    const auto inside = contacts(m, {0.2, 0.5, 0.25}, 0.3);
    ASSERT_EQ(inside.size(), 2u);
    EXPECT_NEAR(inside[0].distance + inside[1].distance, 0.45, 1e-12);
    // From outside (x < 0, z < 0) the fold is a convex edge: one contact at the edge.
    const auto outside = contacts(m, {-0.1, 0.5, -0.1}, 0.3);
    ASSERT_EQ(outside.size(), 1u);
    EXPECT_NEAR(outside[0].distance, std::sqrt(0.02), 1e-12);
    EXPECT_NEAR(outside[0].point.y(), 0.5, 1e-12);
    // Beside the edge, over the floor's underside: the floor's face only.
    const auto below = contacts(m, {0.1, 0.5, -0.2}, 0.3);
    ASSERT_EQ(below.size(), 1u);
    EXPECT_NEAR(below[0].normal.z(), 1.0, 1e-12);
}

TEST(SurfaceContacts, BoxCornerGivesOneVertexContact)
{
    // Three faces of a cube meeting at the origin, each split in two triangles.
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, 1}, {1, 0, 1}};
    m.faces = {{0, 2, 4}, {0, 4, 1}, {0, 1, 6}, {0, 6, 3}, {0, 3, 5}, {0, 5, 2}};
    const auto c = contacts(m, {-0.1, -0.1, -0.1}, 0.2);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_NEAR(c[0].point.norm(), 0.0, 1e-15);
    EXPECT_NEAR(c[0].distance, std::sqrt(0.03), 1e-12);
}

TEST(SurfaceContacts, NothingBeyondTheRadius)
{
    EXPECT_TRUE(contacts(grid(2, false), {1.0, 1.0, 0.31}, 0.3).empty());
}

} // namespace
