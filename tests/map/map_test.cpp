// Normal-volume mapping (paper section 5, Eq. 19-21) and the displacement image.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "map/map_scan.h"
#include "map/normal_volume.h"
#include "map/procedural.h"
#include "metrics/closest_point_index.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

using testing::detail_m;
using testing::make_detailed_sphere_scan;
using testing::make_uv_sphere;

TriangleMesh displaced_subdivision(const TriangleMesh& control, int level) {
  auto r =
      subdivide_displaced(control, level, [](const ControlSample& s) { return detail_m(s.pc); });
  EXPECT_TRUE(r.ok()) << r.status();
  TriangleMesh m = std::move(r->mesh);
  m.uvs.clear();
  m.uv_faces.clear();
  m.scalars.clear();
  return m;
}

TEST(MapSettings, DefaultsAreValid) {
  EXPECT_TRUE(MapSettings{}.validate().ok()) << "default map settings must validate";
  MapSettings bad;
  bad.resolution = 1;
  EXPECT_FALSE(bad.validate().ok()) << "a 1-texel image is rejected";
}

TEST(NormalVolume, CubicSolveRecoversCoordinates) {
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  auto normals = control_vertex_normals(control);
  ASSERT_TRUE(normals.ok());
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0, 1);
  double worst_d = 0, worst_ab = 0;
  for (int i = 0; i < 2000; ++i) {
    NormalVolumeCoordinates c;
    c.face = static_cast<int32_t>(rng() % control.faces.size());
    c.a = U(rng);
    c.b = U(rng) * (1 - c.a);
    c.d = (U(rng) - 0.5) * 0.04;
    const Vec3 p = normal_volume_point(control, *normals, c);
    NormalVolumeCoordinates sol[3];
    const int n = solve_normal_volume_face(control, *normals, c.face, p, 0.05, sol);
    ASSERT_GT(n, 0) << "no root for a point built inside face " << c.face;
    int best = 0;
    for (int k = 1; k < n; ++k)
      if (std::abs(sol[k].d - c.d) < std::abs(sol[best].d - c.d)) best = k;
    worst_d = std::max(worst_d, std::abs(sol[best].d - c.d));
    worst_ab = std::max({worst_ab, std::abs(sol[best].a - c.a), std::abs(sol[best].b - c.b)});
    const Vec3 back = normal_volume_point(control, *normals, sol[best]);
    ASSERT_LT(norm(back - p), 1e-10) << "Eq. 19 residual too large";
  }
  EXPECT_LT(worst_d, 1e-10) << "d not recovered";
  EXPECT_LT(worst_ab, 1e-9) << "(a, b) not recovered";
}

TEST(NormalVolume, FlatRegionDegeneratesToLinear) {
  // All normals equal: the cubic's leading terms vanish; the solve must still work.
  TriangleMesh flat;
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  flat.faces = {{0, 1, 2}};
  flat.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  NormalVolumeCoordinates sol[3];
  const int n = solve_normal_volume_face(flat, flat.normals, 0, {0.2, 0.3, 0.01}, 0.05, sol);
  ASSERT_EQ(n, 1) << "a plane gives one root";
  EXPECT_NEAR(sol[0].d, 0.01, 1e-12) << "height above the plane";
  EXPECT_NEAR(sol[0].a, 0.5, 1e-12) << "weight of corner 0";
  EXPECT_NEAR(sol[0].b, 0.2, 1e-12) << "weight of corner 1";
}

TEST(MapScan, DisplacedSubdivisionMapsExactly) {
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  const TriangleMesh scan = displaced_subdivision(control, 3);
  MapSettings settings;
  settings.resolution = 512;
  auto r = map_scan(control, scan, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  const MapReport& rep = r->report;
  EXPECT_EQ(rep.unmapped_vertices, 0) << format_map_report(rep);
  EXPECT_EQ(rep.folded_vertices, 0) << format_map_report(rep);
  EXPECT_EQ(rep.mapped_vertices, scan.vertex_count());
  EXPECT_GT(rep.covered_fraction, 0.995) << "a closed scan covers its chart";
  auto normals = control_vertex_normals(control);
  ASSERT_TRUE(normals.ok());
  double worst = 0;
  for (int32_t v = 0; v < scan.vertex_count(); ++v) {
    const auto& c = r->scan_coordinates[v];
    ASSERT_TRUE(c.valid()) << "vertex " << v << " unmapped";
    worst = std::max(worst, norm(normal_volume_point(control, *normals, c) - scan.positions[v]));
  }
  EXPECT_LT(worst, 1e-9) << "mapped coordinates do not reproduce the scan";
  EXPECT_NEAR(rep.d_max_m, 0.005, 0.0015) << "displacement range follows the 5 mm detail";
  EXPECT_GT(rep.quantisation_error_m, 0) << "e recorded";
  const auto [lo, hi] = std::minmax_element(r->image.d_m.begin(), r->image.d_m.end());
  EXPECT_NEAR(rep.quantisation_error_m, (double(*hi) - *lo) / 65535 / 2, 1e-12)
      << "e = half a 16-bit step over the image's [d_min, d_max]";
  // Seam passes extrapolate ~1.5 texels into the gutter, so the image may exceed the vertices'
  // range a little (0.5 mm here: slope 0.3 x 2 texels of 0.8 mm).
  EXPECT_NEAR(*lo, rep.d_min_m, 6e-4) << "image range follows the mapped range";
  EXPECT_NEAR(*hi, rep.d_max_m, 6e-4) << "image range follows the mapped range";
}

TEST(MapScan, IndependentScanAcrossSeamsFillsTheChart) {
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 385, 193);  // not aligned with control
  MapSettings settings;
  settings.resolution = 1024;
  auto r = map_scan(control, scan, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  const MapReport& rep = r->report;
  EXPECT_EQ(rep.unmapped_vertices, 0) << format_map_report(rep);
  EXPECT_EQ(rep.folded_vertices, 0) << format_map_report(rep);
  EXPECT_GT(rep.seam_split_triangles, 0) << "the scan crosses the meridian cut and the poles";
  EXPECT_GT(rep.covered_fraction, 0.99) << format_map_report(rep);
  // The image holds d: pc + d(u) nc lies on the scan, at random points of the control surface.
  auto index = ClosestPointIndex::build(scan);
  ASSERT_TRUE(index.ok());
  auto normals = control_vertex_normals(control);
  ASSERT_TRUE(normals.ok());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.05, 0.95);
  double worst = 0, sum = 0;
  for (int i = 0; i < 500; ++i) {
    const int32_t f = static_cast<int32_t>(rng() % control.faces.size());
    const double a = U(rng), b = U(rng) * (1 - a);
    Vec3 pc, nc;
    control_point_and_normal(control, *normals, f, a, b, &pc, &nc);
    const double d = sample_bilinear(r->image, chart_point(control, f, a, b));
    const double e = index->closest(pc + d * nc).distance_m;
    worst = std::max(worst, e);
    sum += e;
  }
  // Bilinear sampling of a piecewise-linear d with ~2.4 mm texels across the scan's kinks.
  EXPECT_LT(worst, 4e-4) << "image displacement off the scan surface by " << worst << " m";
  EXPECT_LT(sum / 500, 5e-5) << "mean offset from the scan surface";
}

TEST(MapScan, CountsFoldsAndUnmappedPoints) {
  // A thin lens (sphere flattened to 4 cm): with a 5 cm normal volume, points near its
  // mid-plane lie in the volumes of both faces -> folds. Points 30 cm away are unmapped.
  TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  for (Vec3& p : control.positions) p.z *= 0.05;
  TriangleMesh scan = displaced_subdivision(control, 2);
  const int32_t base = scan.vertex_count();
  scan.positions.push_back({1.0, 1.0, 1.0});
  scan.positions.push_back({1.01, 1.0, 1.0});
  scan.positions.push_back({1.0, 1.01, 1.0});
  scan.faces.push_back({base, base + 1, base + 2});
  MapSettings settings;
  settings.resolution = 256;
  auto r = map_scan(control, scan, settings);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->report.unmapped_vertices, 3) << format_map_report(r->report);
  EXPECT_EQ(r->report.skipped_triangles, 1) << "the far triangle is skipped";
  EXPECT_GT(r->report.folded_vertices, 0) << "the lens folds: " << format_map_report(r->report);
  settings.max_distance_m = 0.004;
  auto thin = map_scan(control, scan, settings);
  ASSERT_TRUE(thin.ok()) << thin.status();
  EXPECT_LT(thin->report.folded_vertices, r->report.folded_vertices / 4)
      << "a thinner normal volume sees far fewer folds";
}

TEST(MapScan, RejectsBadInput) {
  const TriangleMesh control = make_uv_sphere(0.4, 8, 4);
  TriangleMesh no_uv = control;
  no_uv.uv_faces.clear();
  EXPECT_EQ(map_scan(no_uv, control).status().code(), absl::StatusCode::kFailedPrecondition)
      << "a control mesh without a chart";
  EXPECT_EQ(map_scan(control, TriangleMesh{}).status().code(), absl::StatusCode::kInvalidArgument)
      << "an empty scan";
  TriangleMesh far = control;
  for (Vec3& p : far.positions) p += Vec3{5, 0, 0};
  EXPECT_EQ(map_scan(control, far).status().code(), absl::StatusCode::kFailedPrecondition)
      << "a scan nowhere near the control surface";
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(map_scan(control, control, MapSettings{}, {.on_progress = {}, .stop = stop.get_token()})
                .status()
                .code(),
            absl::StatusCode::kCancelled)
      << "a fired stop token cancels";
}

TEST(DisplacementImage, QuantiseRoundTripWithinE) {
  DisplacementImage img;
  img.width = 64;
  img.height = 32;
  img.d_m.resize(64 * 32);
  for (size_t i = 0; i < img.d_m.size(); ++i)
    img.d_m[i] = static_cast<float>(0.004 * std::sin(0.01 * i));
  DisplacementImage q = img;
  const std::vector<uint16_t> codes = quantise(q);
  DisplacementImage back = q;
  dequantise(back, codes);
  double worst = 0;
  for (size_t i = 0; i < img.d_m.size(); ++i)
    worst = std::max(worst, std::abs(double(back.d_m[i]) - img.d_m[i]));
  EXPECT_LE(worst, q.quantisation_error_m * 1.001 + 1e-9) << "quantisation error above e";
  EXPECT_NEAR(q.quantisation_error_m, 0.008 / 65535 / 2, 1e-9) << "e over [-4, 4] mm";
}

}  // namespace
}  // namespace scanrig
