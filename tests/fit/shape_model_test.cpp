// Shape-constrained deformable model (paper 4.1, Eq. 10-12): invariances and Fig. 6.
#include "fit/shape_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fit/fit_test_support.h"
#include "fit/mesh_quality.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

using fit_testing::icosphere;
using fit_testing::mean_edge;

// An irregular closed mesh: an icosphere with tangentially jittered vertices on an ellipsoid.
TriangleMesh irregular_ellipsoid(int levels, uint32_t seed) {
  TriangleMesh m = icosphere(levels);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const double e = mean_edge(m);
  for (Vec3& p : m.positions) {
    p = normalized(p + 0.15 * e * Vec3{g(rng), g(rng), g(rng)});
    p = Vec3{0.3 * p.x, 0.2 * p.y, 0.5 * p.z};
  }
  return m;
}

double rms(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += squared_norm(a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(a.size()));
}

TEST(ShapeModel, RestShapeHasZeroEnergyAndIsSimilarityInvariant) {
  const TriangleMesh rest = irregular_ellipsoid(3, 1);
  auto model = ShapeModel::build(rest);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->stats().faces_without_frame, 0) << "a closed icosphere has every frame";
  EXPECT_LT(model->energy(rest.positions), 1e-20) << "the rest shape must predict itself";
  // Rotation + uniform scale 1.7 + translation: h is normalised by the frame size, so a
  // similarity costs nothing (the constraint does not fight a uniformly scaled limb).
  const double c = std::cos(0.7), s = std::sin(0.7);
  std::vector<Vec3> moved;
  for (const Vec3& p : rest.positions)
    moved.push_back(1.7 * Vec3{c * p.x - s * p.y, s * p.x + c * p.y, p.z} + Vec3{0.3, -2, 1});
  EXPECT_LT(model->energy(moved), 1e-18) << "similarity transforms must be free";
  std::vector<Vec3> target(moved.size());
  model->mean_prediction(moved, target);
  EXPECT_LT(rms(target, moved), 1e-12) << "mean prediction of a similar copy is itself";
  // A non-uniform stretch is not free.
  std::vector<Vec3> stretched;
  for (const Vec3& p : rest.positions) stretched.push_back({2 * p.x, p.y, p.z});
  EXPECT_GT(model->energy(stretched), 1e-6) << "an anisotropic stretch must cost energy";
}

TEST(ShapeModel, BoundaryFacesGetSubstituteFrames) {
  TriangleMesh m = icosphere(3);
  // Open the sphere: drop the faces around the top.
  std::vector<Face> kept;
  for (const Face& f : m.faces) {
    const double z = (m.positions[f[0]].z + m.positions[f[1]].z + m.positions[f[2]].z) / 3;
    if (z < 0.8) kept.push_back(f);
  }
  m.faces = kept;
  auto model = ShapeModel::build(m);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_GT(model->stats().faces_with_substitute_frame, 0) << "boundary faces need substitutes";
  EXPECT_EQ(model->stats().faces_without_frame, 0) << "every boundary face should get a frame";
  EXPECT_LT(model->energy(m.positions), 1e-20) << "the open rest shape must predict itself";
}

TEST(ShapeModel, RejectsBadMeshes) {
  TriangleMesh m = icosphere(1);
  m.faces[0][1] = 999;
  EXPECT_FALSE(ShapeModel::build(m).ok()) << "index out of range must be rejected";
  m.faces.clear();
  EXPECT_FALSE(ShapeModel::build(m).ok()) << "a mesh without faces must be rejected";
}

// Fig. 6: with no data term, a template whose vertices are displaced by 30 % of the mean edge
// length recovers its shape under the internal force alone (Eq. 12 with e(x) = 0).
TEST(ShapeModel, Fig6RecoversShapeFromHeavyNoise) {
  const TriangleMesh rest = irregular_ellipsoid(3, 2);
  auto model = ShapeModel::build(rest);
  ASSERT_TRUE(model.ok()) << model.status();
  const double e = mean_edge(rest);
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  std::vector<Vec3> x = rest.positions;
  for (Vec3& p : x) p += 0.3 * e * normalized(Vec3{g(rng), g(rng), g(rng)});
  const double noisy_rms = rms(x, rest.positions);
  std::vector<Vec3> target(x.size());
  const double dt_lambda = 0.5;
  int it = 0;
  for (; it < 2000; ++it) {
    model->mean_prediction(x, target);
    double largest = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      const Vec3 step = dt_lambda * (target[i] - x[i]);
      x[i] += step;
      largest = std::max(largest, norm(step));
    }
    if (largest < 1e-6 * e) break;
  }
  const double recovered = rms(x, rest.positions);
  std::printf(
      "Fig. 6: mean edge %.4f m, noise RMS %.4f m (%.0f %%), recovered RMS %.5f m "
      "(%.2f %% of the mean edge) after %d iterations\n",
      e, noisy_rms, 100 * noisy_rms / e, recovered, 100 * recovered / e, it);
  EXPECT_LE(recovered, 0.05 * e) << "vertex RMS to the original must be <= 5 % of the mean edge";
  EXPECT_LT(model->energy(x), 1e-6 * e * e) << "the internal energy must return to ~0";
}

}  // namespace
}  // namespace scanrig

namespace scanrig {
namespace {
TEST(ShapeModel, ZenobiaSourceFrames) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  TriangleMesh m;
  ASSERT_TRUE(fit_testing::read_any((data / "pairs" / "pair_zenobia_source.ply").string(), m));
  auto model = ShapeModel::build(m);
  ASSERT_TRUE(model.ok()) << model.status();
  const MeshQuality q = measure_mesh_quality(m, m);
  std::printf(
      "zenobia source: %d faces, %d substitute frames, %d without frame, max coeff %.2f; "
      "flipped %d, min angle %.2f\n",
      model->stats().faces, model->stats().faces_with_substitute_frame,
      model->stats().faces_without_frame, model->stats().max_coefficient, q.flipped_triangles,
      q.min_angle_deg);
}
}  // namespace
}  // namespace scanrig
