/// \file
/// TriangleQuery: a CGAL AABB tree whose primitives are the faces' bounding boxes, so a box
/// query returns exactly the faces whose boxes overlap it (the contact code then tests the
/// triangles themselves); a brute-force box test gives the same set.

#include "mesh_io/triangle_query.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Bbox_3.h>
#include <CGAL/Intersections_3/Bbox_3_Iso_cuboid_3.h>
#include <CGAL/Simple_cartesian.h>

#include <fmt/format.h>

#include <algorithm>
#include <iterator>
#include <stdexcept>

namespace stalkdem::mesh
{
namespace
{

using Kernel = CGAL::Simple_cartesian<double>;

/// A face reduced to its bounding box. The box is the datum (not the triangle) because the
/// query is "which face boxes meet this box"; CGAL's Bbox_3 / Iso_cuboid_3 test counts
/// touching boxes as meeting, like the closed interval test.
class FaceBoxPrimitive
{
  public:
    using Id = std::uint32_t;
    using Datum = Kernel::Iso_cuboid_3;
    using Point = Kernel::Point_3;

    FaceBoxPrimitive(Id id, const Datum& box) : _box(box), _id(id) {}

    const Datum& datum() const { return _box; }
    Id id() const { return _id; }
    /// Only used to split the primitives while building; the centre keeps the split balanced.
    Point reference_point() const { return CGAL::midpoint((_box.min)(), (_box.max)()); }

  private:
    Datum _box;
    Id _id;
};

using Traits = CGAL::AABB_traits<Kernel, FaceBoxPrimitive>;
using AabbTree = CGAL::AABB_tree<Traits>;

Kernel::Iso_cuboid_3 faceBox(const TriangleMesh& mesh, const std::array<std::uint32_t, 3>& face)
{
    Vec3 lo = mesh.vertices[face[0]];
    Vec3 hi = lo;
    for (std::uint32_t v : {face[1], face[2]})
    {
        lo = lo.cwiseMin(mesh.vertices[v]);
        hi = hi.cwiseMax(mesh.vertices[v]);
    }
    return {lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()};
}

void checkIndices(const TriangleMesh& mesh)
{
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
        for (std::uint32_t v : mesh.faces[f])
            if (v >= mesh.vertices.size())
                throw std::invalid_argument(
                    fmt::format("{}: face {} uses vertex {}, but the mesh has {} vertices",
                                mesh.name, f, v, mesh.vertices.size()));
}

} // namespace

struct TriangleQuery::Tree
{
    AabbTree tree;
};

TriangleQuery::TriangleQuery(const TriangleMesh& mesh) : _tree(std::make_unique<Tree>())
{
    checkIndices(mesh);
    for (std::size_t f = 0; f < mesh.faces.size(); ++f)
        _tree->tree.insert(
            FaceBoxPrimitive(static_cast<std::uint32_t>(f), faceBox(mesh, mesh.faces[f])));
    // Built now rather than lazily on the first query, so that queries stay read-only.
    _tree->tree.build();
}

TriangleQuery::~TriangleQuery() = default;
TriangleQuery::TriangleQuery(TriangleQuery&&) noexcept = default;
TriangleQuery& TriangleQuery::operator=(TriangleQuery&&) noexcept = default;

void TriangleQuery::facesInBox(const Vec3& lo, const Vec3& hi,
                               std::vector<std::uint32_t>& out) const
{
    out.clear();
    // An inverted or NaN box meets nothing; CGAL's overlap test would accept it.
    if (!(lo.array() <= hi.array()).all())
        return;
    const CGAL::Bbox_3 box(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z());
    _tree->tree.all_intersected_primitives(box, std::back_inserter(out));
    // The tree's order depends on its build; force summation needs a canonical one.
    std::sort(out.begin(), out.end());
}

} // namespace stalkdem::mesh
