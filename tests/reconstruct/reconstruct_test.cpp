// Reconstruction from the control mesh and the displacement image (paper section 5 end,
// section 6.3), end to end with the map stage and the Metro-style metric.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "map/map_scan.h"
#include "map/procedural.h"
#include "metrics/surface_distance.h"
#include "reconstruct/reconstruct.h"

namespace scanrig {
namespace {

using testing::detail_m;
using testing::make_detailed_sphere_scan;
using testing::make_uv_sphere;

// Closed and conforming: every undirected edge has exactly two faces, used once in each
// direction (no T-junctions, no cracks, consistent orientation).
void expect_closed_manifold(const TriangleMesh& m, const std::string& what) {
  std::map<std::pair<int32_t, int32_t>, int> directed;
  for (const Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) ++directed[{f[k], f[(k + 1) % 3]}];
  }
  int64_t bad = 0;
  for (const auto& [e, n] : directed) {
    if (n != 1 || !directed.count({e.second, e.first})) ++bad;
  }
  EXPECT_EQ(bad, 0) << what << ": " << bad << " edges are boundary, repeated or mis-oriented";
  const int64_t edges = static_cast<int64_t>(directed.size()) / 2;
  EXPECT_EQ(m.vertex_count() - edges + m.face_count(), 2) << what << ": Euler characteristic";
}

TriangleMesh without_chart(TriangleMesh m) {
  m.uvs.clear();
  m.uv_faces.clear();
  m.scalars.clear();
  return m;
}

TEST(AdaptiveSettings, DefaultsAreValid) {
  EXPECT_TRUE(AdaptiveSettings{}.validate().ok()) << "default adaptive settings must validate";
}

TEST(ReconstructLevel, CountsAndTopologyAtLevels0To4) {
  const TriangleMesh control = make_uv_sphere(0.4, 16, 8);
  DisplacementImage flat;
  flat.width = flat.height = 8;
  flat.d_m.assign(64, 0.002f);
  const int64_t V = control.vertex_count(), F = control.face_count(), E = V + F - 2;
  for (int level = 0; level <= 4; ++level) {
    auto r = reconstruct_level(control, flat, level);
    ASSERT_TRUE(r.ok()) << r.status();
    const int64_t n = int64_t{1} << level;
    EXPECT_EQ(r->mesh.vertex_count(), V + E * (n - 1) + F * (n - 1) * (n - 2) / 2)
        << "vertex count at level " << level;
    EXPECT_EQ(r->mesh.face_count(), F * n * n) << "face count at level " << level;
    expect_closed_manifold(r->mesh, "level " + std::to_string(level));
    EXPECT_EQ(r->binding.size(), r->mesh.positions.size()) << "one binding per vertex";
    EXPECT_EQ(r->mesh.uv_faces.size(), r->mesh.faces.size()) << "the chart is carried over";
  }
  auto bad = reconstruct_level(control, flat, 9);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << "level 9 is rejected";
}

TEST(ReconstructLevel, Level4ReproducesADisplacedSubdivisionExactly) {
  // The scan is itself a displaced level-4 subdivision of the control mesh: mapping and
  // reconstructing at level 4 must give it back (acceptance: mean error <= 0.05 mm).
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  auto truth =
      subdivide_displaced(control, 4, [](const ControlSample& s) { return detail_m(s.pc); });
  ASSERT_TRUE(truth.ok());
  const TriangleMesh scan = without_chart(truth->mesh);
  auto mapped = map_scan(control, scan, MapSettings{});
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  EXPECT_EQ(mapped->report.unmapped_vertices, 0) << format_map_report(mapped->report);
  auto l4 = reconstruct_level(control, mapped->image, 4);
  ASSERT_TRUE(l4.ok()) << l4.status();
  ASSERT_EQ(l4->mesh.vertex_count(), scan.vertex_count()) << "same subdivision";
  double worst_vertex = 0;
  for (int32_t v = 0; v < scan.vertex_count(); ++v) {
    worst_vertex = std::max(worst_vertex, distance(l4->mesh.positions[v], scan.positions[v]));
  }
  MetricSettings ms;
  ms.per_vertex_error = false;
  auto m = evaluate(l4->mesh, scan, ms);
  ASSERT_TRUE(m.ok()) << m.status();
  std::printf("exactness L4: mean %.5f mm RMS %.5f mm max %.5f mm, worst vertex %.5f mm\n",
              m->forward.mean_m * 1e3, m->forward.rms_m * 1e3, m->forward.max_m * 1e3,
              worst_vertex * 1e3);
  EXPECT_LE(m->forward.mean_m, 0.05e-3) << format_metric_report(*m);
  EXPECT_LE(m->backward.mean_m, 0.05e-3) << format_metric_report(*m);
  EXPECT_LT(worst_vertex, 0.5e-3) << "a vertex moved by " << worst_vertex << " m";
}

TEST(ReconstructLevel, IndependentScanLevel3MeetsTheSyntheticTargets) {
  // An independent tessellation (~150k triangles) of a sphere with 5 mm detail, mapped over a
  // coarse control mesh; the paper's tables measure reconstruction -> scan.
  const TriangleMesh control = make_uv_sphere(0.4, 32, 16);
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 385, 193);
  auto mapped = map_scan(control, scan, MapSettings{});
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  std::printf("map: %s\n", format_map_report(mapped->report).c_str());
  double mean[5], rms[5];
  for (int level = 0; level <= 4; ++level) {
    auto rec = reconstruct_level(control, mapped->image, level);
    ASSERT_TRUE(rec.ok()) << rec.status();
    MetricSettings ms;
    ms.per_vertex_error = false;
    ms.both_directions = false;
    auto m = evaluate(rec->mesh, scan, ms);
    ASSERT_TRUE(m.ok()) << m.status();
    mean[level] = m->forward.mean_m;
    rms[level] = m->forward.rms_m;
    std::printf("L%d %7d vertices: mean %.4f mm RMS %.4f mm\n", level, rec->mesh.vertex_count(),
                mean[level] * 1e3, rms[level] * 1e3);
  }
  EXPECT_LE(mean[3], 0.3e-3) << "level 3 mean error";
  EXPECT_LE(rms[3], 0.8e-3) << "level 3 RMS error";
  EXPECT_LT(mean[1], mean[0]) << "refinement reduces the error";
  EXPECT_LT(mean[3], mean[1]) << "refinement reduces the error";
}

TEST(ReconstructAdaptive, RefinesWhereDetailIsAndHasNoCracks) {
  // Detail only on the upper half (z > 0.1): adaptive refinement must concentrate there.
  const TriangleMesh control = make_uv_sphere(0.4, 24, 12);
  auto truth = subdivide_displaced(control, 4, [](const ControlSample& s) {
    return s.pc.z > 0.1 ? detail_m(s.pc) * std::min(1.0, (s.pc.z - 0.1) / 0.05) : 0.0;
  });
  ASSERT_TRUE(truth.ok());
  const TriangleMesh scan = without_chart(truth->mesh);
  auto mapped = map_scan(control, scan, MapSettings{.resolution = 1024});
  ASSERT_TRUE(mapped.ok()) << mapped.status();
  AdaptiveSettings settings;
  settings.target_error_m = 0.1e-3;
  AdaptiveReport report;
  auto ad = reconstruct_adaptive(control, mapped->image, settings, &report);
  ASSERT_TRUE(ad.ok()) << ad.status();
  expect_closed_manifold(ad->mesh, "adaptive mesh");
  EXPECT_NE(report.termination, "max_triangles") << "budget was large enough";
  EXPECT_LT(report.triangles_at_max_depth, report.triangles / 100)
      << "all but a few triangles (stretched texels at the poles) reach the target";
  int64_t upper = 0, lower = 0;
  for (const Face& f : ad->mesh.faces) {
    const double z =
        (ad->mesh.positions[f[0]].z + ad->mesh.positions[f[1]].z + ad->mesh.positions[f[2]].z) / 3;
    (z > 0.1 ? upper : lower)++;
  }
  EXPECT_GT(upper, 5 * lower) << "refinement should concentrate where the detail is";
  auto l4 = reconstruct_level(control, mapped->image, 4);
  ASSERT_TRUE(l4.ok());
  EXPECT_LT(ad->mesh.face_count(), l4->mesh.face_count() / 2) << "adaptive is cheaper than L4";
  MetricSettings ms;
  ms.per_vertex_error = false;
  auto m = evaluate(ad->mesh, scan, ms);
  ASSERT_TRUE(m.ok());
  std::printf("adaptive: %lld triangles (L4 %d), mean %.4f mm RMS %.4f mm\n",
              static_cast<long long>(report.triangles), l4->mesh.face_count(),
              m->forward.mean_m * 1e3, m->forward.rms_m * 1e3);
  EXPECT_LT(m->forward.mean_m, 0.05e-3) << format_metric_report(*m);
}

TEST(ReconstructAdaptive, TriangleBudgetIsRespected) {
  const TriangleMesh control = make_uv_sphere(0.4, 16, 8);
  const TriangleMesh scan = make_detailed_sphere_scan(0.4, 128, 64);
  auto mapped = map_scan(control, scan, MapSettings{.resolution = 512});
  ASSERT_TRUE(mapped.ok());
  AdaptiveSettings settings;
  settings.target_error_m = 0;
  settings.max_triangles = 5000;
  AdaptiveReport report;
  auto ad = reconstruct_adaptive(control, mapped->image, settings, &report);
  ASSERT_TRUE(ad.ok()) << ad.status();
  EXPECT_EQ(report.termination, "max_triangles");
  EXPECT_GE(report.triangles, 5000) << "stops at the budget";
  EXPECT_LT(report.triangles, 5200) << "closure adds only a few triangles past the budget";
  expect_closed_manifold(ad->mesh, "budgeted adaptive mesh");
}

}  // namespace
}  // namespace scanrig
