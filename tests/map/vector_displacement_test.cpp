// Vector displacement (map/vector_displacement.h): the bake and reconstruct_level_vector are
// exact inverses where nothing moves sideways, and where the scalar map misses the scan the
// vector map's levels lie on it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "map/procedural.h"
#include "map/vector_displacement.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

using testing::make_uv_sphere;

DisplacementImage constant_image(int size, float d_m) {
  DisplacementImage image;
  image.width = image.height = size;
  image.d_m.assign(static_cast<size_t>(size) * size, d_m);
  return image;
}

// A sphere as the "scan", answered exactly.
struct SphereScan {
  Vec3 centre;
  double radius = 0;
  Vec3 closest(Vec3 q) const { return centre + radius * normalized(q - centre); }
  double distance(Vec3 q) const { return std::abs(norm(q - centre) - radius); }
  ClosestScanPoint query() const {
    return [this](Vec3 q, double max_m, Vec3* out) {
      if (distance(q) > max_m) return false;
      *out = closest(q);
      return true;
    };
  }
};

TEST(VectorDisplacement, WithNothingToMoveItReproducesTheScalarLevels) {
  const TriangleMesh control = make_uv_sphere(0.4, 16, 8);
  const DisplacementImage scalar = constant_image(256, 0.01f);
  // Every scalar point counts as on the scan: no texel moves sideways.
  const ClosestScanPoint on_scan = [](Vec3 q, double, Vec3* out) {
    *out = q;
    return true;
  };
  VectorDisplacementReport report;
  auto vector = bake_vector_displacement(control, scalar, on_scan, {}, &report);
  ASSERT_TRUE(vector.ok()) << vector.status();
  EXPECT_GT(report.chart_texels, 256 * 256 / 2);
  EXPECT_EQ(report.snapped_texels, 0);
  for (int level : {0, 2, 3}) {
    auto a = reconstruct_level(control, scalar, level);
    auto b = reconstruct_level_vector(control, *vector, level);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->mesh.positions.size(), b->mesh.positions.size());
    ASSERT_EQ(a->mesh.faces, b->mesh.faces) << "the same grid";
    double worst = 0;
    for (size_t v = 0; v < a->mesh.positions.size(); ++v) {
      worst = std::max(worst, norm(a->mesh.positions[v] - b->mesh.positions[v]));
    }
    EXPECT_LT(worst, 1e-8) << "level " << level;
  }
}

TEST(VectorDisplacement, ReachesTheScanWhereTheNormalMissesIt) {
  // The scalar map holds nothing (d = 0): the control sphere is up to 3 cm off a larger sphere
  // shifted sideways, so along most normals the scan is not where the scalar point is.
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  const SphereScan scan{{0.02, 0, 0}, 0.41};
  const DisplacementImage scalar = constant_image(512, 0.0f);
  VectorDisplacementSettings settings;
  settings.snap_from_m = 0.001;
  settings.max_move_m = 0.05;
  VectorDisplacementReport report;
  auto vector = bake_vector_displacement(control, scalar, scan.query(), settings, &report);
  ASSERT_TRUE(vector.ok()) << vector.status();
  EXPECT_GT(report.snapped_texels, report.chart_texels / 2);
  EXPECT_EQ(report.unreached_texels, 0) << "every scalar point is within 5 cm of the scan";
  EXPECT_GT(report.mean_move_m, 0.005);

  auto scalar_l3 = reconstruct_level(control, scalar, 3);
  auto vector_l3 = reconstruct_level_vector(control, *vector, 3);
  ASSERT_TRUE(scalar_l3.ok() && vector_l3.ok());
  double scalar_mean = 0, vector_mean = 0, vector_max = 0;
  for (size_t v = 0; v < vector_l3->mesh.positions.size(); ++v) {
    scalar_mean += scan.distance(scalar_l3->mesh.positions[v]);
    const double e = scan.distance(vector_l3->mesh.positions[v]);
    vector_mean += e;
    vector_max = std::max(vector_max, e);
  }
  scalar_mean /= static_cast<double>(vector_l3->mesh.positions.size());
  vector_mean /= static_cast<double>(vector_l3->mesh.positions.size());
  EXPECT_GT(scalar_mean, 0.008) << "the scalar level is off the scan";
  // Texels within snap_from_m stay where the scalar map has them (up to 1 mm off).
  EXPECT_LT(vector_max, 0.0011) << "every vector level vertex is on the scan or within 1 mm";
  EXPECT_LT(vector_mean, 0.0003);
  const auto d = vector_l3->mesh.scalars.find("displacement_m");
  ASSERT_NE(d, vector_l3->mesh.scalars.end());
  EXPECT_EQ(d->second.size(), vector_l3->mesh.positions.size());
}

TEST(VectorDisplacement, RefusesBadInput) {
  const TriangleMesh control = make_uv_sphere(0.4, 16, 8);
  const SphereScan scan{{0, 0, 0}, 0.4};
  VectorDisplacementSettings bad;
  bad.max_move_m = 0;
  EXPECT_FALSE(bad.validate().ok());
  bad = {};
  bad.snap_from_m = -1;
  EXPECT_FALSE(bad.validate().ok());
  EXPECT_FALSE(bake_vector_displacement(control, DisplacementImage{}, scan.query()).ok())
      << "empty scalar image";
  EXPECT_FALSE(bake_vector_displacement(control, constant_image(64, 0), nullptr).ok())
      << "no closest-point query";
  EXPECT_FALSE(reconstruct_level_vector(control, VectorDisplacementImage{}, 2).ok());
}

}  // namespace
}  // namespace scanrig
