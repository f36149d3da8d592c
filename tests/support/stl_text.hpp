#pragma once
/// \file
/// Test helpers for rigid-body tests: triangle lists written as ASCII STL text (coordinates at
/// 17 significant digits, so the reader's merged vertices are exactly the doubles given here),
/// a per-test scratch directory, and a few meshes built from plain geometry (a triangulated
/// square grid, a fan around a vertex, a box). Tests write these files at run time and name
/// them in the decks they build.

#include "core/types.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace stalkdem::test
{

using Triangle = std::array<Vec3, 3>;

/// ASCII STL text of `triangles`; each facet normal is (b - a) x (c - a), normalised (zero for a
/// degenerate triangle).
inline std::string asciiStl(const std::vector<Triangle>& triangles, const std::string& name = "t")
{
    std::string s = fmt::format("solid {}\n", name);
    for (const Triangle& t : triangles)
    {
        Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
        if (n.norm() > 0.0)
            n.normalize();
        s += fmt::format("  facet normal {:.17g} {:.17g} {:.17g}\n    outer loop\n", n.x(), n.y(),
                         n.z());
        for (const Vec3& v : t)
            s += fmt::format("      vertex {:.17g} {:.17g} {:.17g}\n", v.x(), v.y(), v.z());
        s += "    endloop\n  endfacet\n";
    }
    s += fmt::format("endsolid {}\n", name);
    return s;
}

/// Writes `bytes` to `path` (binary mode, so the bytes are exactly those given).
inline void writeFile(const std::filesystem::path& path, const std::string& bytes)
{
    std::ofstream out(path, std::ios::binary);
    out << bytes;
    ASSERT_TRUE(out.good()) << "cannot write " << path;
}

/// Writes `triangles` as ASCII STL and returns the path.
inline std::filesystem::path writeAsciiStl(const std::filesystem::path& path,
                                           const std::vector<Triangle>& triangles)
{
    writeFile(path, asciiStl(triangles, path.stem().string()));
    return path;
}

/// A fresh directory for the running test, <tmp>/stalkdem_<suite>_<test>_<pid>, removed with
/// its files when the object goes out of scope. ctest runs every TEST as its own process,
/// possibly in parallel, so the name carries the test and the pid.
class ScopedTempDir
{
  public:
    ScopedTempDir()
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        std::string name = fmt::format("stalkdem_{}_{}_{}", info ? info->test_suite_name() : "none",
                                       info ? info->name() : "none", static_cast<long>(::getpid()));
        for (char& c : name)
            if (c == '/')
                c = '_';
        _dir = std::filesystem::temp_directory_path() / name;
        std::filesystem::remove_all(_dir);
        std::filesystem::create_directories(_dir);
    }
    ~ScopedTempDir()
    {
        std::error_code ec;
        std::filesystem::remove_all(_dir, ec);
    }
    ScopedTempDir(const ScopedTempDir&) = delete;
    ScopedTempDir& operator=(const ScopedTempDir&) = delete;
    const std::filesystem::path& path() const { return _dir; }

  private:
    std::filesystem::path _dir;
};

/// Diagonal pattern of a triangulated grid.
enum class Diagonals
{
    kParallel,  ///< every square split from (i, j) to (i+1, j+1): interior vertices have 6 faces
    kUnionJack, ///< alternating diagonals: interior vertices have 4 or 8 faces
};

/// The square [x0, x0 + n h] x [y0, y0 + n h] in the plane z = 0, as n x n squares of side h,
/// each split into two triangles, counter-clockwise seen from +z (normal +z).
inline std::vector<Triangle> squareGrid(int n, double h, double x0, double y0,
                                        Diagonals pattern = Diagonals::kParallel)
{
    std::vector<Triangle> out;
    const auto p = [&](int i, int j) { return Vec3(x0 + i * h, y0 + j * h, 0.0); };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
        {
            const bool main = pattern == Diagonals::kParallel || (i + j) % 2 == 0;
            if (main) // diagonal (i, j) - (i+1, j+1)
            {
                out.push_back({p(i, j), p(i + 1, j), p(i + 1, j + 1)});
                out.push_back({p(i, j), p(i + 1, j + 1), p(i, j + 1)});
            }
            else // diagonal (i+1, j) - (i, j+1)
            {
                out.push_back({p(i, j), p(i + 1, j), p(i, j + 1)});
                out.push_back({p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)});
            }
        }
    return out;
}

/// A flat fan in z = 0 around `centre`: triangles (centre, rim k, rim k+1) over the rim points
/// at the given polar angles (radians, increasing, spanning the full turn) and radii.
inline std::vector<Triangle> fan(const Vec3& centre, const std::vector<double>& angles,
                                 const std::vector<double>& radii)
{
    std::vector<Triangle> out;
    const std::size_t n = angles.size();
    const auto rim = [&](std::size_t k)
    { return Vec3(centre + radii[k] * Vec3(std::cos(angles[k]), std::sin(angles[k]), 0.0)); };
    for (std::size_t k = 0; k < n; ++k)
        out.push_back({centre, rim(k), rim((k + 1) % n)});
    return out;
}

/// Closed axis-aligned box [lo, hi], 12 triangles with outward normals.
inline std::vector<Triangle> box(const Vec3& lo, const Vec3& hi)
{
    const auto c = [&](int i) // corner i: bit 0 -> x, bit 1 -> y, bit 2 -> z
    { return Vec3(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()); };
    // Each face as a quad (a, b, c, d) counter-clockwise seen from outside.
    const std::array<std::array<int, 4>, 6> quads{{
        {0, 2, 3, 1}, // z = lo
        {4, 5, 7, 6}, // z = hi
        {0, 1, 5, 4}, // y = lo
        {2, 6, 7, 3}, // y = hi
        {0, 4, 6, 2}, // x = lo
        {1, 3, 7, 5}, // x = hi
    }};
    std::vector<Triangle> out;
    for (const auto& q : quads)
    {
        out.push_back({c(q[0]), c(q[1]), c(q[2])});
        out.push_back({c(q[0]), c(q[2]), c(q[3])});
    }
    return out;
}

} // namespace stalkdem::test
