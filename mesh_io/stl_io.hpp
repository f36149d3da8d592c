#pragma once
/// \file
/// STL input and output. Reading goes through CGAL (ASCII and binary), merges coincident
/// corners into shared vertices, applies the unit scale and the deck transform, and checks the
/// file: every problem is an InputError whose message starts with the file name.

#include "mesh_io/triangle_mesh.hpp"

#include <Eigen/Geometry>

#include <filesystem>

namespace stalkdem::mesh
{

struct StlOptions
{
    double scale = 1.0; ///< file unit in metres (1e-3 for a file in mm)
    /// Applied after the scale, in metres: x_world = transform * (scale * x_file).
    Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
};

struct StlReadReport
{
    std::size_t degenerate_dropped = 0; ///< zero-area triangles removed (a warning is logged)
};

/// Reads an ASCII or binary STL file. Throws InputError naming the file when it is missing,
/// empty, truncated, not STL, has non-finite coordinates, or has no triangle left.
TriangleMesh readStl(const std::filesystem::path& file, const StlOptions& options = {},
                     StlReadReport* report = nullptr);

/// Writes an ASCII STL whose bytes depend only on the mesh (fixed number format), so a
/// regenerated fixture compares equal byte for byte. Coordinates are written in `unit` metres
/// (1e-3: the file is in mm).
void writeStl(const TriangleMesh& mesh, const std::filesystem::path& file, double unit = 1.0);

} // namespace stalkdem::mesh
