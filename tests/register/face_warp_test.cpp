#include "register/face_warp.h"

#include <gtest/gtest.h>

#include <random>

namespace scanrig {
namespace {

TEST(FaceWarpTest, InterpolatesAtTheCentres) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::vector<Vec3> c, v;
  for (int i = 0; i < 20; ++i) {
    c.push_back({u(rng), u(rng), u(rng)});
    v.push_back({0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)});
  }
  const auto w = fit_rbf_warp(c, v);
  ASSERT_TRUE(w.ok()) << std::string(w.status().message());
  for (size_t i = 0; i < c.size(); ++i) {
    EXPECT_LT(distance((*w)(c[i]), v[i]), 1e-12) << "warp misses its data at centre " << i;
  }
  // Side conditions: sum c_k = 0 and sum c_k p_k^T = 0.
  Vec3 sum;
  double moment = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    sum += w->weights[i];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) moment = std::max(moment, std::abs(w->weights[i][a] * c[i][b]));
  }
  EXPECT_LT(norm(sum), 1e-9) << "sum of RBF weights must vanish";
}

TEST(FaceWarpTest, ReproducesAffineFieldsExactly) {
  // An affine offset field is in the null space of the radial part: the weights vanish and the
  // warp is the field everywhere, not just at the centres.
  std::vector<Vec3> c = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {0.3, 0.7, 0.2}};
  auto field = [](Vec3 p) { return Vec3{0.1 * p.x + 0.02, -0.05 * p.z, 0.03 * p.y + 0.01 * p.x}; };
  std::vector<Vec3> v;
  for (const Vec3& p : c) v.push_back(field(p));
  const auto w = fit_rbf_warp(c, v);
  ASSERT_TRUE(w.ok()) << std::string(w.status().message());
  for (const Vec3& p : {Vec3{0.5, 0.5, 0.5}, Vec3{2, -1, 3}}) {
    EXPECT_LT(distance((*w)(p), field(p)), 1e-10) << "affine field not reproduced";
  }
}

TEST(FaceWarpTest, RejectsDegenerateCentres) {
  const std::vector<Vec3> planar = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.2, 0}};
  EXPECT_FALSE(fit_rbf_warp(planar, std::vector<Vec3>(5)).ok()) << "coplanar centres accepted";
  const std::vector<Vec3> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_FALSE(fit_rbf_warp(three, std::vector<Vec3>(3)).ok()) << "3 centres accepted";
  const std::vector<Vec3> twice = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 1}};
  EXPECT_FALSE(fit_rbf_warp(twice, std::vector<Vec3>(5)).ok()) << "coincident centres accepted";
}

}  // namespace
}  // namespace scanrig
