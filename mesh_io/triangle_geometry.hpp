#pragma once
/// \file
/// Closest point of a triangle to a point, with the feature (face interior, edge or vertex) it
/// lies on. The feature is what lets the contact driver give a sphere one contact, not two,
/// where it sits on an edge or vertex shared by several triangles of a flat surface. The
/// region tests follow the Voronoi-region method of Ericson, "Real-Time Collision Detection"
/// (2005), section 5.1.5, derived from the barycentric coordinates of the projection.

#include "core/types.hpp"

#include <cstdint>

namespace stalkdem::mesh
{

enum class Feature : std::uint8_t
{
    kFace,
    kEdge,   ///< edge (corner index, corner index + 1 mod 3)
    kVertex, ///< corner index
};

struct ClosestPoint
{
    Vec3 point;
    Feature feature = Feature::kFace;
    std::uint8_t index = 0; ///< corner (vertex) or first corner of the edge
};

inline ClosestPoint closestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b,
                                           const Vec3& c)
{
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0.0 && d2 <= 0.0)
        return {a, Feature::kVertex, 0};
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3)
        return {b, Feature::kVertex, 1};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0)
        return {a + (d1 / (d1 - d3)) * ab, Feature::kEdge, 0};
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0.0 && d5 <= d6)
        return {c, Feature::kVertex, 2};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0)
        return {a + (d2 / (d2 - d6)) * ac, Feature::kEdge, 2};
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
        return {b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), Feature::kEdge, 1};
    const double denom = 1.0 / (va + vb + vc);
    return {a + ab * (vb * denom) + ac * (vc * denom), Feature::kFace, 0};
}

} // namespace stalkdem::mesh
