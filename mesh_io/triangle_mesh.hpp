#pragma once
/// \file
/// A triangle mesh as plain arrays: what the STL reader returns, the fixture generators build,
/// and the contact driver queries. Vertices are shared between triangles (the reader merges
/// coincident STL corners), so edges and vertices can be told apart from faces.

#include "core/types.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace stalkdem::mesh
{

struct TriangleMesh
{
    std::string name;                                ///< file or generator name, for messages
    std::vector<Vec3> vertices;                      ///< m
    std::vector<std::array<std::uint32_t, 3>> faces; ///< counter-clockwise seen from outside
};

} // namespace stalkdem::mesh
