/// \file
/// TriangleQuery::facesInBox against a brute-force box test (closed intervals, as the header
/// promises) on a wavy grid and a sphere, for many boxes from tiny to larger than the mesh.

#include "mesh_io/triangle_query.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

using stalkdem::Vec3;
using stalkdem::mesh::TriangleMesh;
using stalkdem::mesh::TriangleQuery;

namespace
{

/// n x n cells of two triangles each over [0, 1]^2, with a deterministic bump in z so that
/// the face boxes differ in all three directions.
TriangleMesh wavyGrid(int n)
{
    TriangleMesh mesh;
    mesh.name = "grid";
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i)
        {
            const double x = double(i) / n;
            const double y = double(j) / n;
            mesh.vertices.emplace_back(x, y, 0.1 * std::sin(7.0 * x) * std::cos(5.0 * y));
        }
    const auto at = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
        {
            mesh.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            mesh.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        }
    return mesh;
}

/// A latitude-longitude sphere of radius 1 centred on (0.5, 0.5, 0.5).
TriangleMesh sphere(int stacks, int slices)
{
    TriangleMesh mesh;
    mesh.name = "sphere";
    const Vec3 centre(0.5, 0.5, 0.5);
    mesh.vertices.push_back(centre + Vec3(0, 0, 1));
    for (int s = 1; s < stacks; ++s)
        for (int k = 0; k < slices; ++k)
        {
            const double theta = std::numbers::pi * s / stacks;
            const double phi = 2.0 * std::numbers::pi * k / slices;
            mesh.vertices.push_back(centre + Vec3(std::sin(theta) * std::cos(phi),
                                                  std::sin(theta) * std::sin(phi),
                                                  std::cos(theta)));
        }
    mesh.vertices.push_back(centre - Vec3(0, 0, 1));
    const auto ring = [slices](int s, int k)
    { return static_cast<std::uint32_t>(1 + (s - 1) * slices + (k % slices)); };
    const auto south = static_cast<std::uint32_t>(mesh.vertices.size() - 1);
    for (int k = 0; k < slices; ++k)
    {
        mesh.faces.push_back({0, ring(1, k), ring(1, k + 1)});
        for (int s = 1; s + 1 < stacks; ++s)
        {
            mesh.faces.push_back({ring(s, k), ring(s + 1, k), ring(s + 1, k + 1)});
            mesh.faces.push_back({ring(s, k), ring(s + 1, k + 1), ring(s, k + 1)});
        }
        mesh.faces.push_back({ring(stacks - 1, k), south, ring(stacks - 1, k + 1)});
    }
    return mesh;
}

std::vector<std::uint32_t> bruteForce(const TriangleMesh& mesh, const Vec3& lo, const Vec3& hi)
{
    std::vector<std::uint32_t> out;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    {
        bool meets = true;
        for (int d = 0; d < 3; ++d)
        {
            double fmin = std::numeric_limits<double>::infinity();
            double fmax = -fmin;
            for (std::uint32_t v : mesh.faces[f])
            {
                fmin = std::min(fmin, mesh.vertices[v][d]);
                fmax = std::max(fmax, mesh.vertices[v][d]);
            }
            meets = meets && fmax >= lo[d] && fmin <= hi[d];
        }
        if (meets)
            out.push_back(static_cast<std::uint32_t>(f));
    }
    return out;
}

/// Compares the query with brute force over `count` random boxes, and checks that the boxes
/// were neither all empty nor all full.
void compareRandomBoxes(const TriangleMesh& mesh, int count, unsigned seed)
{
    const TriangleQuery query(mesh);
    Vec3 lo = mesh.vertices.front();
    Vec3 hi = lo;
    for (const Vec3& v : mesh.vertices)
    {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    const Vec3 margin = 0.2 * (hi - lo);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::uniform_real_distribution<double> log_half(std::log(1e-4), std::log(0.25));
    const auto around = [&](int d)
    { return lo[d] - margin[d] + unit(rng) * (hi - lo + 2 * margin)[d]; };
    std::vector<std::uint32_t> got;
    int empty = 0;
    int partial = 0;
    for (int b = 0; b < count; ++b)
    {
        const Vec3 c(around(0), around(1), around(2));
        const Vec3 h = (hi - lo).maxCoeff() * Vec3(std::exp(log_half(rng)), std::exp(log_half(rng)),
                                                   std::exp(log_half(rng)));
        query.facesInBox(c - h, c + h, got);
        const std::vector<std::uint32_t> want = bruteForce(mesh, c - h, c + h);
        ASSERT_EQ(got, want) << mesh.name << " box " << b;
        empty += want.empty() ? 1 : 0;
        partial += !want.empty() && want.size() < mesh.faces.size() ? 1 : 0;
    }
    // The boxes must exercise both outcomes, else equality above proves little.
    EXPECT_GT(empty, count / 20) << mesh.name;
    EXPECT_GT(partial, count / 10) << mesh.name;
}

} // namespace

TEST(TriangleQuery, GridMatchesBruteForceOnManyBoxes)
{
    const TriangleMesh mesh = wavyGrid(10);
    ASSERT_EQ(mesh.faces.size(), 200u);
    compareRandomBoxes(mesh, 3000, 1u);
}

TEST(TriangleQuery, SphereMatchesBruteForceOnManyBoxes)
{
    const TriangleMesh mesh = sphere(16, 24);
    ASSERT_EQ(mesh.faces.size(), 2u * 24u * 15u);
    compareRandomBoxes(mesh, 3000, 2u);
}

TEST(TriangleQuery, TouchingBoxesMeet)
{
    // A flat grid lies in z = 0: a box whose bottom is exactly z = 0 meets it, one starting
    // just above does not; likewise for a box ending exactly at the grid's edge x = 0.
    TriangleMesh mesh = wavyGrid(4);
    for (Vec3& v : mesh.vertices)
        v.z() = 0.0;
    const TriangleQuery query(mesh);
    std::vector<std::uint32_t> out;
    query.facesInBox(Vec3(0.1, 0.1, 0.0), Vec3(0.2, 0.2, 1.0), out);
    EXPECT_EQ(out, bruteForce(mesh, Vec3(0.1, 0.1, 0.0), Vec3(0.2, 0.2, 1.0)));
    EXPECT_FALSE(out.empty());
    query.facesInBox(Vec3(0.1, 0.1, 1e-300), Vec3(0.2, 0.2, 1.0), out);
    EXPECT_TRUE(out.empty());
    query.facesInBox(Vec3(-1.0, 0.0, -1.0), Vec3(0.0, 1.0, 1.0), out);
    EXPECT_EQ(out, bruteForce(mesh, Vec3(-1.0, 0.0, -1.0), Vec3(0.0, 1.0, 1.0)));
    EXPECT_EQ(out.size(), 8u); // both triangles of the 4 cells in the column at x = 0
}

TEST(TriangleQuery, OutputIsClearedAndSorted)
{
    const TriangleMesh mesh = sphere(8, 12);
    const TriangleQuery query(mesh);
    std::vector<std::uint32_t> out = {999, 998, 997};
    query.facesInBox(Vec3(-1, -1, -1), Vec3(2, 2, 2), out);
    std::vector<std::uint32_t> all(mesh.faces.size());
    for (std::size_t f = 0; f < all.size(); ++f)
        all[f] = static_cast<std::uint32_t>(f);
    EXPECT_EQ(out, all);
    query.facesInBox(Vec3(5, 5, 5), Vec3(6, 6, 6), out);
    EXPECT_TRUE(out.empty());
}

TEST(TriangleQuery, InvertedOrNanBoxMeetsNothing)
{
    const TriangleMesh mesh = wavyGrid(3);
    const TriangleQuery query(mesh);
    std::vector<std::uint32_t> out = {1};
    query.facesInBox(Vec3(1, 1, 1), Vec3(0, 0, 0), out);
    EXPECT_TRUE(out.empty());
    const double nan = std::numeric_limits<double>::quiet_NaN();
    query.facesInBox(Vec3(nan, -1, -1), Vec3(2, 2, 2), out);
    EXPECT_TRUE(out.empty());
}

TEST(TriangleQuery, EmptyAndSingleFaceMeshes)
{
    const TriangleMesh empty;
    const TriangleQuery none(empty);
    std::vector<std::uint32_t> out = {7};
    none.facesInBox(Vec3(-1, -1, -1), Vec3(1, 1, 1), out);
    EXPECT_TRUE(out.empty());

    TriangleMesh one;
    one.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    one.faces = {{0, 1, 2}};
    const TriangleQuery single(one);
    single.facesInBox(Vec3(0.9, 0.9, -1), Vec3(2, 2, 1), out);
    EXPECT_EQ(out, std::vector<std::uint32_t>{0}); // the face's box, not the face, is tested
    single.facesInBox(Vec3(1.1, 0, 0), Vec3(2, 2, 1), out);
    EXPECT_TRUE(out.empty());
}

TEST(TriangleQuery, MovedQueryStillAnswers)
{
    const TriangleMesh mesh = wavyGrid(5);
    TriangleQuery first(mesh);
    TriangleQuery moved(std::move(first));
    std::vector<std::uint32_t> out;
    moved.facesInBox(Vec3(0.3, 0.3, -1), Vec3(0.5, 0.5, 1), out);
    EXPECT_EQ(out, bruteForce(mesh, Vec3(0.3, 0.3, -1), Vec3(0.5, 0.5, 1)));
    EXPECT_FALSE(out.empty());
}

TEST(TriangleQuery, FaceIndexOutOfRangeIsRejected)
{
    TriangleMesh mesh;
    mesh.name = "broken";
    mesh.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    mesh.faces = {{0, 1, 3}};
    EXPECT_THROW(TriangleQuery{mesh}, std::invalid_argument);
}
