#pragma once
/// \file
/// Which parts of a triangle mesh a sphere touches. A sphere on a triangulated surface must get
/// the contacts the continuous surface would give it: one on a flat surface, wherever it sits
/// relative to the triangles' shared edges and vertices; two in a concave crease; one on a
/// convex edge or corner. The rule: the closest point of every nearby triangle is found with
/// its feature (face interior, edge, vertex); a face-interior point is a contact; an edge point
/// is a contact only when every triangle sharing that edge reports that edge, and a vertex point
/// only when every triangle sharing the vertex reports that vertex. A feature reported by only
/// some of its triangles is the shadow of a closer point of a neighbour (the neighbour's face or
/// a feature of its own), so it is dropped. This is the Voronoi-region test of the polyhedral
/// surface; it needs coincident corners merged into shared vertices (the STL reader does that).

#include "mesh_io/triangle_mesh.hpp"

#include <span>
#include <vector>

namespace stalkdem::mesh
{

/// Per-mesh counts of triangles around each edge and vertex.
class MeshTopology
{
  public:
    explicit MeshTopology(const TriangleMesh& mesh);
    /// Triangles sharing the edge from corner k to corner k + 1 of face f.
    std::uint32_t edgeFaces(std::uint32_t f, unsigned k) const { return _edge_faces[3 * f + k]; }
    std::uint32_t vertexFaces(std::uint32_t v) const { return _vertex_faces[v]; }

  private:
    std::vector<std::uint32_t> _edge_faces, _vertex_faces;
};

struct SurfaceContact
{
    Vec3 point;             ///< closest surface point, mesh frame
    Vec3 normal;            ///< unit, from the sphere centre to the point (into the mesh)
    double distance = 0;    ///< centre to point; overlap = radius - distance
    std::uint32_t face = 0; ///< lowest-index triangle reporting the point
};

/// Contacts of the sphere (centre, radius) with the faces `candidates` (ascending, a superset
/// of every face within `radius`). `scratch` is reused between calls to avoid allocation.
/// The contacts come out in ascending face order, so their sum does not depend on the caller.
struct SurfaceScratch
{
    struct Hit
    {
        Vec3 point;
        double distance;
        std::uint32_t face;
        std::uint32_t key_a, key_b; ///< edge vertices (sorted) or the vertex (key_b = key_a)
        std::uint8_t feature;       ///< Feature
        std::uint8_t corner;
    };
    std::vector<Hit> hits;
};

void findSurfaceContacts(const TriangleMesh& mesh, const MeshTopology& topo, const Vec3& centre,
                         double radius, std::span<const std::uint32_t> candidates,
                         SurfaceScratch& scratch, std::vector<SurfaceContact>& out);

} // namespace stalkdem::mesh
