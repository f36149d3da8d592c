/// \file
/// ASCII STL output with a fixed number format ("{:.9g}": nine significant digits, enough to
/// keep 1 nm in a 1 m part), so the bytes depend only on the mesh: a regenerated fixture
/// compares equal with cmp. Facet normals are the normalised cross products of the corners in
/// the stored order (right-hand rule), so they always agree with the winding.

#include "mesh_io/stl_io.hpp"

#include <Eigen/Geometry>
#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace stalkdem::mesh
{

namespace
{

/// The STL solid name: one token (whitespace would end it for other readers).
std::string solidName(const TriangleMesh& mesh, const std::filesystem::path& file)
{
    std::string name = mesh.name.empty() ? file.stem().string() : mesh.name;
    for (char& ch : name)
        if (std::isspace(static_cast<unsigned char>(ch)))
            ch = '_';
    return name.empty() ? std::string("mesh") : name;
}

/// + 0.0 turns -0.0 into 0.0 so that "-0" never appears.
void putTriple(fmt::memory_buffer& out, const char* prefix, const Vec3& v)
{
    fmt::format_to(std::back_inserter(out), "{}{:.9g} {:.9g} {:.9g}\n", prefix, v.x() + 0.0,
                   v.y() + 0.0, v.z() + 0.0);
}

} // namespace

void writeStl(const TriangleMesh& mesh, const std::filesystem::path& file, double unit)
{
    if (!(unit > 0.0) || !std::isfinite(unit))
        throw std::invalid_argument(fmt::format("writeStl: unit must be > 0, got {}", unit));
    const std::string name = solidName(mesh, file);
    fmt::memory_buffer out;
    fmt::format_to(std::back_inserter(out), "solid {}\n", name);
    const auto nv = mesh.vertices.size();
    for (const auto& f : mesh.faces)
    {
        if (f[0] >= nv || f[1] >= nv || f[2] >= nv)
            throw std::invalid_argument(fmt::format(
                "writeStl: mesh \"{}\" has a face with a vertex index out of range", mesh.name));
        const Vec3 a = mesh.vertices[f[0]] / unit;
        const Vec3 b = mesh.vertices[f[1]] / unit;
        const Vec3 c = mesh.vertices[f[2]] / unit;
        Vec3 n = (b - a).cross(c - a);
        const double len = n.norm();
        n = len > 0.0 ? Vec3(n / len) : Vec3::Zero();
        putTriple(out, "  facet normal ", n);
        fmt::format_to(std::back_inserter(out), "    outer loop\n");
        putTriple(out, "      vertex ", a);
        putTriple(out, "      vertex ", b);
        putTriple(out, "      vertex ", c);
        fmt::format_to(std::back_inserter(out), "    endloop\n  endfacet\n");
    }
    fmt::format_to(std::back_inserter(out), "endsolid {}\n", name);

    std::ofstream stream(file, std::ios::binary | std::ios::trunc);
    if (!stream)
        throw InputError(fmt::format("{}: cannot open the file for writing", file.string()));
    stream.write(out.data(), static_cast<std::streamsize>(out.size()));
    stream.close();
    if (!stream)
        throw InputError(fmt::format("{}: writing the STL file failed", file.string()));
}

} // namespace stalkdem::mesh
