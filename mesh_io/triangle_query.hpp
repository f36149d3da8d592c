#pragma once
/// \file
/// Proximity queries on one mesh through a CGAL AABB tree. The tree lives behind a pointer so
/// that CGAL's headers stay inside mesh_io/.

#include "mesh_io/triangle_mesh.hpp"

#include <memory>
#include <vector>

namespace stalkdem::mesh
{

class TriangleQuery
{
  public:
    explicit TriangleQuery(const TriangleMesh& mesh); ///< the mesh must outlive the query
    ~TriangleQuery();
    TriangleQuery(TriangleQuery&&) noexcept;
    TriangleQuery& operator=(TriangleQuery&&) noexcept;

    /// Indices (ascending) of the faces whose bounding boxes meet the box [lo, hi].
    void facesInBox(const Vec3& lo, const Vec3& hi, std::vector<std::uint32_t>& out) const;

  private:
    struct Tree;
    std::unique_ptr<Tree> _tree;
};

} // namespace stalkdem::mesh
