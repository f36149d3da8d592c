/// \file
/// readStl: ASCII and binary cubes, scale and transform, and one InputError per bad input whose
/// message must name the file and the reason. Expected geometry is written out here, not taken
/// from the reader; binary files are written by the test itself (little-endian, as the format).

#include "mesh_io/stl_io.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using stalkdem::InputError;
using stalkdem::Vec3;
using stalkdem::mesh::readStl;
using stalkdem::mesh::StlOptions;
using stalkdem::mesh::StlReadReport;
using stalkdem::mesh::TriangleMesh;

namespace
{

using Triangle = std::array<Vec3, 3>;

/// The 10 mm cube of tests/data/stl/cube_ascii.stl, corner by corner, outward normals.
std::vector<Triangle> cubeTriangles()
{
    const std::array<Vec3, 8> v = {Vec3(0, 0, 0),    Vec3(10, 0, 0), Vec3(10, 10, 0),
                                   Vec3(0, 10, 0),   Vec3(0, 0, 10), Vec3(10, 0, 10),
                                   Vec3(10, 10, 10), Vec3(0, 10, 10)};
    const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                          {3, 7, 6}, {3, 6, 2}, {0, 4, 7}, {0, 7, 3}, {1, 2, 6}, {1, 6, 5}};
    std::vector<Triangle> out;
    for (const auto& t : f)
        out.push_back({v[t[0]], v[t[1]], v[t[2]]});
    return out;
}

fs::path cubeAsciiFile()
{
    return fs::path(STALKDEM_SOURCE_DIR) / "tests/data/stl/cube_ascii.stl";
}

std::string asciiStl(const std::vector<Triangle>& triangles)
{
    std::ostringstream s;
    s.precision(17);
    s << "solid test\n";
    for (const Triangle& t : triangles)
    {
        s << "  facet normal 0 0 0\n    outer loop\n";
        for (const Vec3& p : t)
            s << "      vertex " << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
        s << "    endloop\n  endfacet\n";
    }
    s << "endsolid test\n";
    return s.str();
}

void appendFloat(std::string& bytes, float value)
{
    std::uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    for (int i = 0; i < 4; ++i)
        bytes.push_back(static_cast<char>((bits >> (8 * i)) & 0xffu));
}

std::string binaryStl(const std::vector<Triangle>& triangles, const std::string& header = "")
{
    std::string bytes = header.substr(0, 80);
    bytes.resize(80, '\0');
    const auto n = static_cast<std::uint32_t>(triangles.size());
    for (int i = 0; i < 4; ++i)
        bytes.push_back(static_cast<char>((n >> (8 * i)) & 0xffu));
    for (const Triangle& t : triangles)
    {
        for (int k = 0; k < 3; ++k)
            appendFloat(bytes, 0.0f); // normal: readers recompute it
        for (const Vec3& p : t)
            for (int k = 0; k < 3; ++k)
                appendFloat(bytes, static_cast<float>(p[k]));
        bytes.append(2, '\0');
    }
    return bytes;
}

std::string readText(const fs::path& file)
{
    std::ifstream in(file, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// The faces as corner coordinates, so that two meshes compare independently of indexing.
std::vector<Triangle> corners(const TriangleMesh& mesh)
{
    std::vector<Triangle> out;
    for (const auto& f : mesh.faces)
        out.push_back({mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]]});
    return out;
}

class StlRead : public ::testing::Test
{
  protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        _dir = fs::temp_directory_path() / (std::string("stalkdem_stl_") + info->name() + "_" +
                                            std::to_string(std::random_device{}()));
        fs::create_directories(_dir);
    }
    void TearDown() override { fs::remove_all(_dir); }

    fs::path write(const std::string& name, const std::string& bytes) const
    {
        const fs::path file = _dir / name;
        std::ofstream(file, std::ios::binary) << bytes;
        return file;
    }

    /// The message of the InputError readStl throws; fails the test when none is thrown.
    static std::string errorOf(const fs::path& file, const StlOptions& options = {})
    {
        try
        {
            readStl(file, options);
        }
        catch (const InputError& e)
        {
            return e.what();
        }
        ADD_FAILURE() << "no InputError for " << file;
        return {};
    }

    fs::path _dir;
};

::testing::AssertionResult hasAll(const std::string& text, std::initializer_list<std::string> parts)
{
    for (const std::string& part : parts)
        if (text.find(part) == std::string::npos)
            return ::testing::AssertionFailure() << "'" << part << "' not in: " << text;
    return ::testing::AssertionSuccess();
}

::testing::AssertionResult startsWithPath(const std::string& text, const fs::path& file)
{
    if (text.rfind(file.string() + ": ", 0) == 0)
        return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure()
           << "does not start with '" << file.string() << ": ': " << text;
}

} // namespace

TEST_F(StlRead, AsciiCubeHasTwelveFacesAndEightSharedVertices)
{
    const TriangleMesh mesh = readStl(cubeAsciiFile());
    EXPECT_EQ(mesh.faces.size(), 12u);
    ASSERT_EQ(mesh.vertices.size(), 8u);
    EXPECT_EQ(corners(mesh), cubeTriangles());
    EXPECT_EQ(mesh.name, cubeAsciiFile().string());
}

TEST_F(StlRead, BinaryCubeReadsToTheSameMeshAsAscii)
{
    const TriangleMesh ascii = readStl(cubeAsciiFile());
    const TriangleMesh binary = readStl(write("cube.stl", binaryStl(cubeTriangles())));
    EXPECT_EQ(binary.vertices, ascii.vertices);
    EXPECT_EQ(binary.faces, ascii.faces);
}

TEST_F(StlRead, BinaryWhoseHeaderBeginsWithSolidIsReadAsBinary)
{
    const fs::path file = write("solid_header.stl", binaryStl(cubeTriangles(), "solid cube\n"));
    const TriangleMesh mesh = readStl(file);
    EXPECT_EQ(mesh.faces.size(), 12u);
    EXPECT_EQ(mesh.vertices.size(), 8u);
    EXPECT_EQ(corners(mesh), cubeTriangles());
}

TEST_F(StlRead, AsciiVariantsReadLikeTheCube)
{
    std::string crlf;
    for (char c : asciiStl(cubeTriangles()))
        crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    std::string tab = "\n\t solid\tname with words\n" + asciiStl(cubeTriangles()).substr(11);
    for (const auto& [name, text] : {std::pair{"crlf.stl", crlf}, std::pair{"tab.stl", tab}})
    {
        const TriangleMesh mesh = readStl(write(name, text));
        EXPECT_EQ(corners(mesh), cubeTriangles()) << name;
        EXPECT_EQ(mesh.vertices.size(), 8u) << name;
    }
}

TEST_F(StlRead, ScaleThenTransformIsApplied)
{
    StlOptions options;
    options.scale = 1e-3;
    options.transform = Eigen::Translation3d(1.0, 2.0, 3.0) *
                        Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitZ());
    const TriangleMesh mesh = readStl(cubeAsciiFile(), options);
    const std::vector<Triangle> expected = cubeTriangles();
    ASSERT_EQ(mesh.faces.size(), expected.size());
    const std::vector<Triangle> got = corners(mesh);
    // A quarter turn about z maps (x, y, z) to (-y, x, z); the translation is in metres and
    // is not scaled. Tolerance: a few ulps of the 3 m coordinates.
    for (std::size_t f = 0; f < expected.size(); ++f)
        for (int k = 0; k < 3; ++k)
        {
            const Vec3& p = expected[f][k];
            const Vec3 want(1.0 - 1e-3 * p.y(), 2.0 + 1e-3 * p.x(), 3.0 + 1e-3 * p.z());
            EXPECT_LT((got[f][k] - want).norm(), 1e-14) << "face " << f << " corner " << k;
        }
}

TEST_F(StlRead, NonPositiveScaleIsAnError)
{
    StlOptions options;
    options.scale = -1.0;
    const std::string what = errorOf(cubeAsciiFile(), options);
    EXPECT_TRUE(startsWithPath(what, cubeAsciiFile()));
    EXPECT_TRUE(hasAll(what, {"scale must be a positive finite number", "got -1"}));
}

TEST_F(StlRead, MissingFileIsAnError)
{
    const fs::path file = _dir / "nowhere.stl";
    const std::string what = errorOf(file);
    EXPECT_TRUE(startsWithPath(what, file));
    EXPECT_TRUE(hasAll(what, {"STL file not found", "expected an ASCII or binary STL file"}));
}

TEST_F(StlRead, DirectoryIsAnError)
{
    const std::string what = errorOf(_dir);
    EXPECT_TRUE(startsWithPath(what, _dir));
    EXPECT_TRUE(hasAll(what, {"is a directory"}));
}

TEST_F(StlRead, EmptyFileIsAnError)
{
    const fs::path file = write("empty.stl", "");
    const std::string what = errorOf(file);
    EXPECT_TRUE(startsWithPath(what, file));
    EXPECT_TRUE(hasAll(what, {"empty file (0 bytes)", "expected an ASCII STL", "binary STL"}));

    const fs::path blank = write("blank.stl", " \n\n\t \n");
    EXPECT_TRUE(hasAll(errorOf(blank), {blank.string(), "only whitespace (6 bytes)"}));
}

TEST_F(StlRead, TruncatedBinaryIsAnError)
{
    const std::string bytes = binaryStl(cubeTriangles());
    ASSERT_EQ(bytes.size(), 684u); // 84 + 50 * 12
    const fs::path file = write("cut.stl", bytes.substr(0, 500));
    EXPECT_EQ(errorOf(file),
              file.string() +
                  ": truncated binary STL: header says 12 triangles (684 bytes expected), file "
                  "has 500 bytes");

    // Cut inside the 80-byte header: zero bytes, so binary data, and too short for any STL.
    const fs::path stub = write("stub.stl", bytes.substr(0, 40));
    EXPECT_TRUE(hasAll(errorOf(stub), {stub.string() + ": ", "40 bytes of binary data",
                                       "shorter than the 84-byte binary STL header"}));
}

TEST_F(StlRead, TruncatedBinaryWithSolidHeaderIsAnError)
{
    const std::string bytes = binaryStl(cubeTriangles(), "solid exported by some CAD");
    const fs::path file = write("cut_solid.stl", bytes.substr(0, 634));
    EXPECT_EQ(errorOf(file),
              file.string() +
                  ": truncated binary STL: header says 12 triangles (684 bytes expected), file "
                  "has 634 bytes");
}

TEST_F(StlRead, BinaryWithTrailingBytesIsAnError)
{
    const fs::path file = write("long.stl", binaryStl(cubeTriangles()) + std::string(16, '\0'));
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": not a binary STL: header says 12 triangles (684 bytes "
                                 "expected), file has 700 bytes");
}

TEST_F(StlRead, BinaryWithNoTrianglesIsAnError)
{
    const fs::path file = write("none.stl", binaryStl({}));
    EXPECT_EQ(errorOf(file),
              file.string() + ": STL file has no triangles: expected at least one facet");
}

TEST_F(StlRead, AsciiMissingEndsolidIsAnError)
{
    std::string text = readText(cubeAsciiFile());
    text.erase(text.rfind("endsolid"));
    const fs::path file = write("no_end.stl", text);
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": truncated ASCII STL: no 'endsolid' after 12 facets: expected "
                                 "'endsolid' to close the 'solid' of line 1");
}

TEST_F(StlRead, AsciiCutMidFacetIsAnError)
{
    // Facet k of the cube file starts on line 2 + 7 (k - 1); cut facet 5 inside its 2nd vertex.
    const std::string text = readText(cubeAsciiFile());
    std::size_t pos = 0;
    for (int line = 1; line < 33; ++line)
        pos = text.find('\n', pos) + 1;
    const fs::path file = write("cut_facet.stl", text.substr(0, pos + 14));
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": truncated ASCII STL: facet 5 starting at line 30 is cut off "
                                 "before 'endfacet' (file ends at line 33)");
}

TEST_F(StlRead, AsciiFacetWithoutEndfacetIsAnError)
{
    std::string text = readText(cubeAsciiFile());
    const std::size_t end = text.find("endfacet");
    text.erase(end, 8);
    const fs::path file = write("open_facet.stl", text);
    EXPECT_TRUE(startsWithPath(errorOf(file), file));
    EXPECT_TRUE(hasAll(errorOf(file),
                       {"facet 1 (line 2) is not closed by 'endfacet' before 'facet' at line 9"}));
}

TEST_F(StlRead, AsciiQuadIsAnError)
{
    std::string text = asciiStl(cubeTriangles());
    text.insert(text.find("    endloop"), "      vertex 1 2 3\n");
    const fs::path file = write("quad.stl", text);
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": facet 1 (line 2) has more than 3 vertices: only triangles are "
                                 "supported");
}

TEST_F(StlRead, AsciiNonNumericCoordinateIsAnError)
{
    std::string text = asciiStl(cubeTriangles());
    text.replace(text.find("vertex 0 0 0") + 9, 1, "zero");
    const fs::path file = write("word.stl", text);
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": line 4: vertex coordinate 'zero' is not a number: expected "
                                 "three numbers after 'vertex'");
}

TEST_F(StlRead, TextFileIsNotAnStl)
{
    const fs::path file = write("notes.stl", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string what = errorOf(file);
    EXPECT_TRUE(startsWithPath(what, file));
    EXPECT_TRUE(hasAll(what, {"not an STL file: text beginning with 'v' instead of 'solid'",
                              "expected an ASCII STL"}));

    const fs::path solid_text = write("solid_text.stl", "solid state physics notes\n");
    EXPECT_TRUE(hasAll(errorOf(solid_text), {solid_text.string() + ": ", "not an STL file",
                                             "no facet and no 'endsolid'"}));
}

TEST_F(StlRead, RandomBytesAreNotAnStl)
{
    std::mt19937 rng(12345);
    std::string bytes(1000, '\0');
    for (char& c : bytes)
        c = static_cast<char>(rng() & 0xffu);
    const fs::path file = write("noise.stl", bytes);
    const std::string what = errorOf(file);
    EXPECT_TRUE(startsWithPath(what, file));
    EXPECT_TRUE(hasAll(what, {"binary STL: header says", "bytes expected), file has 1000 bytes"}));
}

TEST_F(StlRead, NonFiniteCoordinatesAreAnError)
{
    std::vector<Triangle> cube = cubeTriangles();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    // The NaN corner is placed after a finite corner it would compare equal to if NaN were
    // ordered like a number, so a merge would hide it.
    cube[3][1] = Vec3(10, nan, 10);
    const fs::path bin_nan = write("nan.stl", binaryStl(cube));
    EXPECT_EQ(errorOf(bin_nan), bin_nan.string() +
                                    ": facet 4 of 12 has a non-finite vertex coordinate (10, nan, "
                                    "10): expected finite numbers");

    cube[3][1] = Vec3(10, 10, -inf);
    const fs::path bin_inf = write("inf.stl", binaryStl(cube));
    EXPECT_TRUE(hasAll(errorOf(bin_inf),
                       {bin_inf.string() + ": facet 4 of 12", "-inf", "expected finite numbers"}));

    std::string text = asciiStl(cubeTriangles());
    text.replace(text.find("vertex 0 0 0") + 9, 1, "nan");
    const fs::path ascii_nan = write("nan_ascii.stl", text);
    EXPECT_EQ(errorOf(ascii_nan), ascii_nan.string() +
                                      ": line 4: non-finite vertex coordinate 'nan': expected "
                                      "finite numbers");

    text = asciiStl(cubeTriangles());
    text.replace(text.find("vertex 0 0 0") + 9, 1, "1e999");
    const fs::path ascii_big = write("overflow.stl", text);
    EXPECT_TRUE(hasAll(errorOf(ascii_big),
                       {ascii_big.string() + ": ", "non-finite", "expected finite numbers"}));
}

TEST_F(StlRead, DegenerateTrianglesAreDroppedAndCounted)
{
    std::vector<Triangle> triangles = cubeTriangles();
    // The cube's box diagonal squared is 300 mm^2, so the threshold area is 3e-10 mm^2.
    triangles.push_back({Vec3(0, 0, 0), Vec3(0, 0, 0), Vec3(10, 0, 0)});     // repeated corner
    triangles.push_back({Vec3(0, 0, 0), Vec3(5, 0, 0), Vec3(10, 0, 0)});     // collinear
    triangles.push_back({Vec3(0, 0, 0), Vec3(10, 0, 0), Vec3(5, 1e-12, 0)}); // 5e-12 mm^2
    triangles.push_back({Vec3(0, 0, 0), Vec3(10, 0, 0), Vec3(5, 1e-6, 0)});  // 5e-6: kept
    for (const auto& [name, bytes] : {std::pair{"degenerate_ascii.stl", asciiStl(triangles)},
                                      std::pair{"degenerate_binary.stl", binaryStl(triangles)}})
    {
        StlReadReport report;
        const TriangleMesh mesh = readStl(write(name, bytes), {}, &report);
        EXPECT_EQ(report.degenerate_dropped, 3u) << name;
        ASSERT_EQ(mesh.faces.size(), 13u) << name;
        // The two corners only the dropped triangles used are gone too.
        EXPECT_EQ(mesh.vertices.size(), 9u) << name;
        std::vector<Triangle> expected = cubeTriangles();
        expected.push_back(triangles.back());
        const std::vector<Triangle> got = corners(mesh);
        for (std::size_t f = 0; f < expected.size(); ++f)
            for (int k = 0; k < 3; ++k)
                EXPECT_LT((got[f][k] - expected[f][k]).norm(), 1e-6) << name << " face " << f;
    }
}

TEST_F(StlRead, OnlyDegenerateTrianglesIsAnError)
{
    const std::vector<Triangle> triangles = {
        {Vec3(0, 0, 0), Vec3(0, 0, 0), Vec3(1, 0, 0)},
        {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)},
        {Vec3(1, 1, 1), Vec3(1, 1, 1), Vec3(1, 1, 1)},
    };
    const fs::path file = write("flat.stl", asciiStl(triangles));
    EXPECT_EQ(errorOf(file), file.string() +
                                 ": no triangle left: all 3 triangles are degenerate (zero area "
                                 "or a repeated vertex): expected a surface with non-zero area");
}

TEST_F(StlRead, AsciiWithNoFacetsIsAnError)
{
    const fs::path file = write("hollow.stl", "solid hollow\nendsolid hollow\n");
    EXPECT_EQ(errorOf(file),
              file.string() + ": ASCII STL has no triangles: expected at least one facet");
}
