#pragma once
// Exact point-to-triangle queries shared by fitting (closest points, paper section 4), mapping
// (section 5) and metrics (section 6.1, Metro-style distances).
#include <cstdint>

#include "core/vec.h"

namespace scanrig {

/// Which feature of the triangle the closest point lies on. Used by callers that treat
/// vertex/edge hits differently from interior hits (e.g. sign of a distance, normal volumes).
enum class TriangleFeature : uint8_t {
  kFace,     ///< strictly inside
  kEdgeAB,   ///< on edge a-b (excluding its end points)
  kEdgeBC,   ///< on edge b-c
  kEdgeCA,   ///< on edge c-a
  kVertexA,  ///< at vertex a
  kVertexB,
  kVertexC,
};

struct ClosestPointOnTriangle {
  Vec3 point;                   ///< the closest point of the (closed) triangle to the query
  Vec3 barycentric;             ///< (u, v, w) with point = u a + v b + w c, u + v + w = 1, all >= 0
  double squared_distance = 0;  ///< |p - point|^2, m^2
  TriangleFeature feature = TriangleFeature::kFace;
};

/// Closest point on triangle abc to p: Ericson, "Real-Time Collision Detection", section 5.1.5
/// (Voronoi-region tests, no square roots). Degenerate triangles (zero area: collinear or
/// coincident corners) are handled by falling back to the closest of the three edge segments, so
/// the result is always finite for finite input.
ClosestPointOnTriangle point_triangle_closest(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

/// Closest point on segment ab to p; `t` gets the parameter in [0, 1] (point = a + t (b - a)).
Vec3 point_segment_closest(Vec3 p, Vec3 a, Vec3 b, double* t = nullptr);

/// Unnormalised face normal (b - a) x (c - a): its length is twice the area.
inline Vec3 triangle_normal_scaled(Vec3 a, Vec3 b, Vec3 c) { return cross(b - a, c - a); }
inline double triangle_area(Vec3 a, Vec3 b, Vec3 c) {
  return 0.5 * norm(triangle_normal_scaled(a, b, c));
}

/// Barycentric coordinates of p projected onto the plane of abc (may be negative outside);
/// zero vector for a degenerate triangle.
Vec3 barycentric_coordinates(Vec3 p, Vec3 a, Vec3 b, Vec3 c);

}  // namespace scanrig
