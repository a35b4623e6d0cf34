#include "mesh/triangle_geometry.h"

#include <gtest/gtest.h>

#include <random>

namespace scanrig {
namespace {

// Brute force: dense barycentric grid plus exact segment queries on the edges (the closest
// point is either interior, found approximately by the grid, or on an edge, found exactly).
double brute_force_sq(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
  double best = 1e300;
  const int n = 200;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; i + j <= n; ++j) {
      const double u = double(i) / n, v = double(j) / n;
      best = std::min(best, squared_norm(p - ((1 - u - v) * a + u * b + v * c)));
    }
  }
  for (auto [x, y] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
    best = std::min(best, squared_norm(p - point_segment_closest(p, x, y)));
  }
  return best;
}

TEST(PointTriangleClosest, MatchesBruteForceOnRandomTriangles) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto rv = [&] { return Vec3{u(rng), u(rng), u(rng)}; };
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 a = rv(), b = rv(), c = rv(), p = 2.0 * rv();
    const ClosestPointOnTriangle r = point_triangle_closest(p, a, b, c);
    const double bf = brute_force_sq(p, a, b, c);
    // The grid only overestimates, so the exact answer must never be worse than it.
    EXPECT_LE(r.squared_distance, bf + 1e-12) << "trial " << trial << ": not the closest point";
    EXPECT_NEAR(std::sqrt(r.squared_distance), std::sqrt(bf), 2e-2)
        << "trial " << trial << ": far from brute force";
    const Vec3 from_bary = r.barycentric.x * a + r.barycentric.y * b + r.barycentric.z * c;
    EXPECT_NEAR(distance(from_bary, r.point), 0, 1e-12) << "barycentric does not give the point";
    EXPECT_NEAR(r.barycentric.x + r.barycentric.y + r.barycentric.z, 1, 1e-12);
    EXPECT_GE(std::min({r.barycentric.x, r.barycentric.y, r.barycentric.z}), -1e-12)
        << "closest point outside the triangle";
    EXPECT_NEAR(r.squared_distance, squared_norm(p - r.point), 1e-12);
  }
}

TEST(PointTriangleClosest, ClassifiesEveryVoronoiRegion) {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  struct Case {
    Vec3 p;
    TriangleFeature f;
    Vec3 q;
  };
  const Case cases[] = {
      {{0.2, 0.2, 1}, TriangleFeature::kFace, {0.2, 0.2, 0}},
      {{-1, -1, 0.5}, TriangleFeature::kVertexA, a},
      {{2, -0.5, 0}, TriangleFeature::kVertexB, b},
      {{-0.5, 2, -3}, TriangleFeature::kVertexC, c},
      {{0.5, -1, 0}, TriangleFeature::kEdgeAB, {0.5, 0, 0}},
      {{1, 1, 0}, TriangleFeature::kEdgeBC, {0.5, 0.5, 0}},
      {{-1, 0.25, 2}, TriangleFeature::kEdgeCA, {0, 0.25, 0}},
  };
  for (const Case& k : cases) {
    const ClosestPointOnTriangle r = point_triangle_closest(k.p, a, b, c);
    EXPECT_EQ(r.feature, k.f) << "query " << k.p.x << "," << k.p.y << "," << k.p.z;
    EXPECT_NEAR(distance(r.point, k.q), 0, 1e-14) << "query " << k.p.x << "," << k.p.y;
  }
  // A point on the triangle is its own closest point, exactly.
  const ClosestPointOnTriangle on = point_triangle_closest({0.25, 0.5, 0}, a, b, c);
  EXPECT_EQ(on.squared_distance, 0.0) << "a point in the triangle has distance 0";
}

TEST(PointTriangleClosest, DegenerateTrianglesGiveFiniteExactAnswers) {
  // Collinear corners: the closest point is on the segment hull.
  const ClosestPointOnTriangle r =
      point_triangle_closest({0.5, 1, 0}, {0, 0, 0}, {1, 0, 0}, {2, 0, 0});
  EXPECT_TRUE(is_finite(r.point)) << "degenerate triangle gave a non-finite point";
  EXPECT_NEAR(r.squared_distance, 1.0, 1e-14) << "collinear triangle distance";
  // All corners equal.
  const ClosestPointOnTriangle s =
      point_triangle_closest({0, 0, 3}, {1, 1, 1}, {1, 1, 1}, {1, 1, 1});
  EXPECT_NEAR(s.squared_distance, 1 + 1 + 4, 1e-12) << "point triangle distance";
}

TEST(Barycentric, RecoversCoordinatesInThePlane) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 3, 1};
  const Vec3 w = barycentric_coordinates(0.2 * a + 0.3 * b + 0.5 * c, a, b, c);
  EXPECT_NEAR(w.x, 0.2, 1e-12);
  EXPECT_NEAR(w.y, 0.3, 1e-12);
  EXPECT_NEAR(w.z, 0.5, 1e-12);
}

}  // namespace
}  // namespace scanrig
