#include "mesh_io/surface_contacts.hpp"

#include "mesh_io/triangle_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace stalkdem::mesh
{

MeshTopology::MeshTopology(const TriangleMesh& mesh)
{
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> edges;
    _vertex_faces.assign(mesh.vertices.size(), 0);
    auto edgeKey = [&](std::uint32_t f, unsigned k)
    {
        const std::uint32_t a = mesh.faces[f][k], b = mesh.faces[f][(k + 1) % 3];
        return std::pair<std::uint32_t, std::uint32_t>(std::min(a, b), std::max(a, b));
    };
    for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
        for (unsigned k = 0; k < 3; ++k)
        {
            ++edges[edgeKey(f, k)];
            ++_vertex_faces[mesh.faces[f][k]];
        }
    _edge_faces.resize(3 * mesh.faces.size());
    for (std::uint32_t f = 0; f < mesh.faces.size(); ++f)
        for (unsigned k = 0; k < 3; ++k)
            _edge_faces[3 * f + k] = edges[edgeKey(f, k)];
}

namespace
{

/// Two reports of the same point: the same surface point seen from two triangles, when
/// round-off classifies a point on a shared edge as interior to both.
bool samePoint(const Vec3& a, const Vec3& b, double radius)
{
    constexpr double kRelative = 1e-9;
    return (a - b).squaredNorm() <= (kRelative * radius) * (kRelative * radius);
}

/// Whether every triangle around the hit's feature reported that feature.
bool allNeighboursAgree(const std::vector<SurfaceScratch::Hit>& hits, const SurfaceScratch::Hit& h,
                        std::uint32_t expected)
{
    std::uint32_t count = 0;
    for (const auto& o : hits)
        count += o.feature == h.feature && o.key_a == h.key_a && o.key_b == h.key_b;
    return count == expected;
}

/// Whether a lower-index triangle already reported the same feature.
bool reportedEarlier(const std::vector<SurfaceScratch::Hit>& hits, std::size_t k)
{
    for (std::size_t o = 0; o < k; ++o)
        if (hits[o].feature == hits[k].feature && hits[o].key_a == hits[k].key_a &&
            hits[o].key_b == hits[k].key_b)
            return true;
    return false;
}

/// The surface's closest point to the centre is always a contact. The agreement rules accept it
/// in exact arithmetic; round-off can make the triangles around a vertex of a tilted flat mesh
/// report a mix of that vertex and edge points a few ulps from it, and then every report is
/// rejected. Adding the closest report back when no accepted contact coincides with it
/// changes nothing where the rules worked.
void keepClosest(const std::vector<SurfaceScratch::Hit>& hits, const Vec3& centre, double radius,
                 std::vector<SurfaceContact>& out)
{
    if (hits.empty())
        return;
    const auto closest =
        std::min_element(hits.begin(), hits.end(),
                         [](const SurfaceScratch::Hit& a, const SurfaceScratch::Hit& b)
                         { return a.distance < b.distance; });
    // An accepted contact as close as the closest report stands for it: on a flat surface two
    // reports within 1e-9 R in distance are the same contact seen from two triangles.
    constexpr double kNear = 1e-9;
    const bool present = std::any_of(out.begin(), out.end(),
                                     [&](const SurfaceContact& c)
                                     { return c.distance <= closest->distance + kNear * radius; });
    if (present)
        return;
    SurfaceContact c{closest->point, (closest->point - centre) / closest->distance,
                     closest->distance, closest->face};
    // keep ascending face order: the caller's force sum depends only on the geometry
    const auto at = std::find_if(out.begin(), out.end(),
                                 [&](const SurfaceContact& o) { return o.face > c.face; });
    out.insert(at, c);
}

} // namespace

void findSurfaceContacts(const TriangleMesh& mesh, const MeshTopology& topo, const Vec3& centre,
                         double radius, std::span<const std::uint32_t> candidates,
                         SurfaceScratch& scratch, std::vector<SurfaceContact>& out)
{
    out.clear();
    auto& hits = scratch.hits;
    hits.clear();
    const double r2 = radius * radius;
    for (const std::uint32_t f : candidates)
    {
        const auto& tri = mesh.faces[f];
        const ClosestPoint cp = closestPointOnTriangle(
            centre, mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]);
        const double d2 = (cp.point - centre).squaredNorm();
        if (!(d2 < r2) || d2 == 0.0)
            continue;
        SurfaceScratch::Hit h{
            cp.point, std::sqrt(d2), f, 0, 0, static_cast<std::uint8_t>(cp.feature), cp.index};
        if (cp.feature == Feature::kEdge)
            std::tie(h.key_a, h.key_b) = std::minmax(tri[cp.index], tri[(cp.index + 1) % 3]);
        else if (cp.feature == Feature::kVertex)
            h.key_a = h.key_b = tri[cp.index];
        hits.push_back(h);
    }
    for (std::size_t k = 0; k < hits.size(); ++k)
    {
        const auto& h = hits[k];
        const auto feature = static_cast<Feature>(h.feature);
        if (feature == Feature::kEdge &&
            (reportedEarlier(hits, k) ||
             !allNeighboursAgree(hits, h, topo.edgeFaces(h.face, h.corner))))
            continue;
        if (feature == Feature::kVertex &&
            (reportedEarlier(hits, k) || !allNeighboursAgree(hits, h, topo.vertexFaces(h.key_a))))
            continue;
        const bool duplicate = std::any_of(out.begin(), out.end(),
                                           [&](const SurfaceContact& c)
                                           { return samePoint(c.point, h.point, radius); });
        if (duplicate)
            continue;
        out.push_back({h.point, (h.point - centre) / h.distance, h.distance, h.face});
    }
    keepClosest(hits, centre, radius, out);
}

} // namespace stalkdem::mesh
