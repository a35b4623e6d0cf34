#include "mesh/triangle_geometry.h"

#include <algorithm>

namespace scanrig {

Vec3 point_segment_closest(Vec3 p, Vec3 a, Vec3 b, double* t_out) {
  const Vec3 ab = b - a;
  const double len2 = dot(ab, ab);
  double t = len2 > 0 ? dot(p - a, ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  if (t_out) *t_out = t;
  return a + t * ab;
}

namespace {

ClosestPointOnTriangle make(Vec3 p, Vec3 q, Vec3 bary, TriangleFeature f) {
  return {q, bary, squared_norm(p - q), f};
}

// Zero-area triangle: the closed triangle is the union of its edges, so the closest point is
// the best of the three segment queries.
ClosestPointOnTriangle degenerate_closest(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  double t_ab = 0, t_bc = 0, t_ca = 0;
  const Vec3 q_ab = point_segment_closest(p, a, b, &t_ab);
  const Vec3 q_bc = point_segment_closest(p, b, c, &t_bc);
  const Vec3 q_ca = point_segment_closest(p, c, a, &t_ca);
  const double d_ab = squared_norm(p - q_ab), d_bc = squared_norm(p - q_bc),
               d_ca = squared_norm(p - q_ca);
  auto edge_feature = [](double t, TriangleFeature from, TriangleFeature to, TriangleFeature e) {
    return t <= 0 ? from : (t >= 1 ? to : e);
  };
  if (d_ab <= d_bc && d_ab <= d_ca) {
    return {q_ab,
            {1 - t_ab, t_ab, 0},
            d_ab,
            edge_feature(t_ab, TriangleFeature::kVertexA, TriangleFeature::kVertexB,
                         TriangleFeature::kEdgeAB)};
  }
  if (d_bc <= d_ca) {
    return {q_bc,
            {0, 1 - t_bc, t_bc},
            d_bc,
            edge_feature(t_bc, TriangleFeature::kVertexB, TriangleFeature::kVertexC,
                         TriangleFeature::kEdgeBC)};
  }
  return {q_ca,
          {t_ca, 0, 1 - t_ca},
          d_ca,
          edge_feature(t_ca, TriangleFeature::kVertexC, TriangleFeature::kVertexA,
                       TriangleFeature::kEdgeCA)};
}

}  // namespace

ClosestPointOnTriangle point_triangle_closest(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  // A zero-area triangle makes the face-region denominator vanish; detect it relative to the
  // edge lengths so that the test is scale-free.
  const double area2 = squared_norm(cross(ab, ac));
  const double scale2 = std::max({squared_norm(ab), squared_norm(ac), squared_norm(c - b)});
  if (!(area2 > 1e-24 * scale2 * scale2)) return degenerate_closest(p, a, b, c);

  // Vertex region A.
  const Vec3 ap = p - a;
  const double d1 = dot(ab, ap);
  const double d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return make(p, a, {1, 0, 0}, TriangleFeature::kVertexA);

  // Vertex region B.
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp);
  const double d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return make(p, b, {0, 1, 0}, TriangleFeature::kVertexB);

  // Edge region AB.
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return make(p, a + v * ab, {1 - v, v, 0}, TriangleFeature::kEdgeAB);
  }

  // Vertex region C.
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp);
  const double d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return make(p, c, {0, 0, 1}, TriangleFeature::kVertexC);

  // Edge region AC.
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return make(p, a + w * ac, {1 - w, 0, w}, TriangleFeature::kEdgeCA);
  }

  // Edge region BC.
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return make(p, b + w * (c - b), {0, 1 - w, w}, TriangleFeature::kEdgeBC);
  }

  // Face region.
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom;
  const double w = vc * denom;
  return make(p, a + v * ab + w * ac, {1 - v - w, v, w}, TriangleFeature::kFace);
}

Vec3 barycentric_coordinates(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  const Vec3 v0 = b - a, v1 = c - a, v2 = p - a;
  const double d00 = dot(v0, v0), d01 = dot(v0, v1), d11 = dot(v1, v1);
  const double d20 = dot(v2, v0), d21 = dot(v2, v1);
  const double den = d00 * d11 - d01 * d01;
  if (!(den > 0)) return {};
  const double v = (d11 * d20 - d01 * d21) / den;
  const double w = (d00 * d21 - d01 * d20) / den;
  return {1 - v - w, v, w};
}

}  // namespace scanrig
