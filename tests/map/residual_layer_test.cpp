// The residual layer: scan surface outside every normal volume is cut out, kept and skinned,
// and with it the reconstruction explains the whole scan.
#include "map/residual_layer.h"

#include <gtest/gtest.h>

#include "map/map_scan.h"
#include "map/procedural.h"
#include "mesh/primitives.h"
#include "metrics/surface_distance.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

using testing::make_detailed_sphere_scan;
using testing::make_uv_sphere;

// A sphere scan with a "prop" 20 cm beyond its surface, far outside every normal volume.
struct PropScene {
  TriangleMesh control = make_uv_sphere(0.4, 32, 16);
  TriangleMesh scan;
  int32_t prop_first_face = 0;
  PropScene() {
    scan = make_detailed_sphere_scan(0.4, 96, 48);
    TriangleMesh prop = icosphere(3, 0.05);
    const int32_t base = scan.vertex_count();
    prop_first_face = scan.face_count();
    for (const Vec3& p : prop.positions) scan.positions.push_back(p + Vec3{0.65, 0, 0});
    for (const Face& f : prop.faces) scan.faces.push_back({base + f[0], base + f[1], base + f[2]});
    scan.normals.clear();
    SkinInfluences bone;
    bone.weight[0] = 1;
    control.skin.assign(control.positions.size(), bone);
    for (size_t v = 0; v < control.positions.size(); ++v) {
      control.skin[v].bone[0] = control.positions[v].x > 0 ? 1 : 2;
    }
  }
};

TEST(ResidualLayer, CarriesWhatNoNormalVolumeHolds) {
  const PropScene s;
  MapSettings map_settings;
  map_settings.resolution = 256;
  const StatusOr<MapResult> mapped = map_scan(s.control, s.scan, map_settings);
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  EXPECT_GT(mapped->report.unmapped_area_fraction, 0.005) << "the prop is outside the volumes";
  const StatusOr<ResidualLayer> r =
      extract_residual_layer(s.scan, mapped->scan_coordinates, s.control);
  ASSERT_TRUE(r.ok()) << r.status();
  const int32_t prop_faces = s.scan.face_count() - s.prop_first_face;
  EXPECT_EQ(r->report.triangles, prop_faces) << "the prop, all of it and nothing else";
  EXPECT_EQ(r->report.components, 1) << "one patch";
  ASSERT_EQ(r->report.patches.size(), 1u) << "one patch";
  EXPECT_EQ(r->report.patches[0].triangles, prop_faces) << "the patch is the prop";
  EXPECT_EQ(r->report.patches[0].bones, std::vector<int32_t>{1}) << "it follows bone 1 only";
  ASSERT_EQ(r->vertex_patch.size(), r->mesh.positions.size()) << "every vertex has its patch";
  for (const int32_t p : r->vertex_patch) EXPECT_EQ(p, 0) << "the one patch";
  EXPECT_NEAR(r->report.area_fraction, mapped->report.unmapped_area_fraction, 1e-9)
      << "the cut is what the map left out";
  ASSERT_EQ(r->mesh.skin.size(), r->mesh.positions.size()) << "the layer is skinned";
  for (const SkinInfluences& w : r->mesh.skin) {
    ASSERT_EQ(w.bone[0], 1) << "skinned like the nearest control vertex (the +x side)";
  }
  // With the layer beside it, the reconstruction explains the whole scan.
  const StatusOr<ReconstructedMesh> level = reconstruct_level(s.control, mapped->image, 2);
  ASSERT_TRUE(level.ok()) << level.status();
  TriangleMesh avatar = level->mesh;
  avatar.normals.clear();
  avatar.uvs.clear();
  avatar.uv_faces.clear();
  avatar.skin.clear();
  avatar.scalars.clear();
  avatar.colors.clear();
  const int32_t base = avatar.vertex_count();
  avatar.positions.insert(avatar.positions.end(), r->mesh.positions.begin(),
                          r->mesh.positions.end());
  for (const Face& f : r->mesh.faces)
    avatar.faces.push_back({base + f[0], base + f[1], base + f[2]});
  MetricSettings metric;
  metric.samples = 200'000;
  const StatusOr<MetricReport> without = evaluate(level->mesh, s.scan, metric);
  const StatusOr<MetricReport> with = evaluate(avatar, s.scan, metric);
  ASSERT_TRUE(without.ok() && with.ok());
  EXPECT_LT(without->backward.within_5mm_fraction, 0.995) << "the prop is missing without it";
  EXPECT_GT(with->backward.within_5mm_fraction, 0.999) << "nothing lost with it";

  ResidualSettings off;
  off.enabled = false;
  const StatusOr<ResidualLayer> none =
      extract_residual_layer(s.scan, mapped->scan_coordinates, s.control, off);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->mesh.faces.empty()) << "disabled: no layer";
}

TEST(ResidualLayer, IsReducedToItsBudgetAndRejectsBadInput) {
  const PropScene s;
  std::vector<NormalVolumeCoordinates> unmapped(s.scan.positions.size());  // all face -1
  ResidualSettings budget;
  budget.max_triangles = 2000;
  const StatusOr<ResidualLayer> r = extract_residual_layer(s.scan, unmapped, s.control, budget);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->report.triangles, 2000) << "the budget holds";
  EXPECT_GT(r->report.triangles, 500) << "not reduced to nothing";
  EXPECT_GT(r->report.cluster_cell_m, 0) << "reduced";
  EXPECT_NEAR(r->report.area_fraction, 1.0, 1e-9) << "everything was cut";
  unmapped.pop_back();
  EXPECT_EQ(extract_residual_layer(s.scan, unmapped, s.control).status().code(),
            absl::StatusCode::kInvalidArgument)
      << "coordinates for another scan";
  budget.max_triangles = 10;
  EXPECT_FALSE(budget.validate().ok()) << "a budget of 10 triangles";
}

}  // namespace
}  // namespace scanrig
