#include "mesh/sample.h"

#include <gtest/gtest.h>

#include "mesh/normals.h"
#include "mesh/primitives.h"

namespace scanrig {
namespace {

TEST(SampleSurface, IsAreaUniformAcrossFacesAndInsideEachFace) {
  // Triangle 0 has area 0.5, triangle 1 area 2: expected share 1/5 and 4/5.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 0, 0}, {7, 0, 0}, {5, 2, 0}};
  m.faces = {{0, 1, 2}, {3, 4, 5}};
  const int64_t n = 100000;
  const auto s = sample_surface(m, n, 42);
  ASSERT_EQ(static_cast<int64_t>(s.size()), n);
  int64_t in0 = 0;
  // Within the small triangle, split into 4 congruent sub-triangles by midpoints: each should
  // get a quarter (uniform inside the face, not just across faces).
  std::array<int64_t, 4> quarter{};
  for (const SurfaceSample& p : s) {
    ASSERT_GE(std::min({p.barycentric.x, p.barycentric.y, p.barycentric.z}), 0);
    if (p.face == 0) {
      ++in0;
      const double u = p.barycentric.y, v = p.barycentric.z;
      const int q = u > 0.5 ? 1 : (v > 0.5 ? 2 : (u + v < 0.5 ? 0 : 3));
      ++quarter[q];
      EXPECT_NEAR(distance(p.position, {u, v, 0}), 0, 1e-12);
    }
  }
  // Chi-square with 1 degree of freedom for the face split; 10.8 is p = 0.001.
  const double e0 = n * 0.2, e1 = n * 0.8;
  const double chi2 = (in0 - e0) * (in0 - e0) / e0 + (n - in0 - e1) * (n - in0 - e1) / e1;
  EXPECT_LT(chi2, 10.8) << "face shares not proportional to area: " << in0 << " of " << n;
  double chi2q = 0;
  for (int64_t q : quarter) chi2q += (q - in0 / 4.0) * (q - in0 / 4.0) / (in0 / 4.0);
  EXPECT_LT(chi2q, 16.3) << "not uniform inside a face (3 dof, p = 0.001)";
}

TEST(SampleSurface, IsReproducibleBySeedAndCarriesNormals) {
  TriangleMesh m = icosphere(2);
  compute_vertex_normals(m);
  const auto a = sample_surface(m, 1000, 5), b = sample_surface(m, 1000, 5);
  const auto c = sample_surface(m, 1000, 6);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].position, b[i].position) << "same seed, different point " << i;
    ASSERT_GT(dot(a[i].normal, a[i].position), 0.95) << "sphere sample normal not outward";
  }
  EXPECT_NE(a[0].position, c[0].position) << "different seeds gave the same first point";
  EXPECT_EQ(to_point_cloud(a).size(), 1000);
  EXPECT_TRUE(sample_surface(TriangleMesh{}, 10, 1).empty());
}

}  // namespace
}  // namespace scanrig
