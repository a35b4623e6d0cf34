// The fit stage (paper section 4.2): settings, Fig. 7 on real head scans, synthetic subjects
// with ground truth, robustness (far scans, no normals, cancellation).
#include "fit/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stop_token>

#include "fit/fit_test_support.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

using namespace fit_testing;

// Area-uniform samples of each head scan (both meshes have fewer vertices than this).
constexpr int64_t kFig7ScanSamples = 60000;

TEST(FitSettings, DefaultsAreValidAndBadValuesRejected) {
  EXPECT_TRUE(FitSettings{}.validate().ok()) << "the documented defaults must be valid";
  FitSettings s;
  s.k_nearest = 0;
  EXPECT_FALSE(s.validate().ok()) << "k = 0 must be rejected";
  s = {};
  s.annealing_rate = 1;
  EXPECT_FALSE(s.validate().ok()) << "an annealing rate of 1 never cools";
  s = {};
  s.step_size = -1;
  EXPECT_FALSE(s.validate().ok()) << "a negative step must be rejected";
  s = {};
  s.lambda = std::nan("");
  EXPECT_FALSE(s.validate().ok()) << "NaN lambda must be rejected";
  EXPECT_TRUE(parse_fit_mode("cicp").ok()) << "cicp is a mode";
  EXPECT_FALSE(parse_fit_mode("nope").ok()) << "unknown modes are errors";
}

// Fig. 7: a regular sphere fitted to head scans by ICP, constrained ICP and constrained RPM.
// The scans are given as area-uniform samples of the scan meshes (a scanner's point cloud;
// nefertiti's own vertices crowd in the face); the distance is the Metro scan-to-mesh RMS.
// Acceptance (Fig. 7): RPM has the lowest RMS, and no flipped or degenerate triangles.
TEST(FitFig7, SphereToHeadsRpmLowestRmsWithoutFolds) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  std::printf("\nFig. 7: icosphere (2562 vertices) to head scans; scan-to-mesh distances, mm\n");
  std::printf("%-22s %-5s %8s %8s %8s %6s %6s %8s %6s %7s\n", "scan", "mode", "mean", "rms", "max",
              "flips", "degen", "minang", "iters", "time_s");
  for (const char* name : {"lee_perry_smith_head.obj", "nefertiti_lowres.obj"}) {
    TriangleMesh scan_mesh;
    ASSERT_TRUE(read_any((data / "scans_heads" / name).string(), scan_mesh)) << name;
    // Nefertiti is in millimetres (about 495 units tall); the fit works
    // in metres with T_final = (1 mm)^2.
    if (std::string(name).rfind("nefertiti", 0) == 0)
      for (Vec3& p : scan_mesh.positions) p = 0.001 * p;
    const PointCloud scan = uniform_scan(scan_mesh, kFig7ScanSamples);
    const Bounds b = bounds_of(scan.positions);
    const Vec3 half = 0.5 * b.size();
    const TriangleMesh sphere = icosphere(4, std::max({half.x, half.y, half.z}), b.center());
    double rms_by_mode[3] = {0, 0, 0};
    MeshQuality rpm_quality;
    for (FitMode mode : {FitMode::kIcp, FitMode::kConstrainedIcp, FitMode::kRpm}) {
      FitSettings settings;
      settings.mode = mode;
      // The sphere's 54-degree triangles must shear to follow a head: no angle floor beyond
      // the degenerate one.
      settings.min_angle_fraction = 0;
      auto r = fit(sphere, scan, settings);
      ASSERT_TRUE(r.ok()) << r.status();
      const DirectionalDistance d = surface_to_surface(scan_mesh, r->mesh);
      const MeshQuality& q = r->report.output_quality;
      std::printf("%-22s %-5s %8.3f %8.3f %8.3f %6d %6d %8.2f %6d %7.3f\n", name,
                  fit_mode_name(mode), 1000 * d.mean_m, 1000 * d.rms_m, 1000 * d.max_m,
                  q.flipped_triangles, q.degenerate_triangles, q.min_angle_deg,
                  r->report.iterations, r->report.total_seconds);
      rms_by_mode[static_cast<int>(mode)] = d.rms_m;
      if (mode == FitMode::kRpm) {
        rpm_quality = q;
        for (const FitTemperatureReport& t : r->report.temperatures)
          std::printf("    T %9.3g: %3d iterations%s, step %8.3g m, matched %.3f\n",
                      t.temperature_m2, t.iterations, t.converged ? " (converged)" : "",
                      t.largest_step_m, t.matched_fraction);
        std::printf("    %lld vertex steps held back by the fold guard; %s\n",
                    static_cast<long long>(r->report.guarded_vertex_steps),
                    r->report.message.c_str());
      }
    }
    const double rpm = rms_by_mode[static_cast<int>(FitMode::kRpm)];
    EXPECT_LT(rpm, rms_by_mode[static_cast<int>(FitMode::kIcp)])
        << name << ": RPM must have a lower scan-to-mesh RMS than ICP";
    EXPECT_LT(rpm, rms_by_mode[static_cast<int>(FitMode::kConstrainedIcp)])
        << name << ": RPM must have a lower scan-to-mesh RMS than constrained ICP";
    EXPECT_EQ(rpm_quality.flipped_triangles, 0) << name << ": RPM must not fold triangles";
    EXPECT_EQ(rpm_quality.degenerate_triangles, 0)
        << name << ": RPM must not leave degenerate triangles";
  }
}

// A synthetic subject with ground truth: an ellipsoid with 5 mm procedural detail, scanned with
// 1 mm noise and 5 % holes; the template is a coarser, differently proportioned ellipsoid (what
// registration leaves). Until synth/ provides subjects of both templates.
struct SyntheticSubject {
  TriangleMesh truth;  // clean surface
  PointCloud scan;
};

Vec3 ellipsoid_point(Vec3 unit, Vec3 radii, bool detail) {
  Vec3 p{radii.x * unit.x, radii.y * unit.y, radii.z * unit.z};
  if (detail) {
    const double bump =
        0.005 * std::sin(25 * p.x) * std::sin(21 * p.y + 0.3) * std::sin(23 * p.z + 1);
    p += bump * unit;
  }
  return p;
}

SyntheticSubject make_subject(uint32_t seed) {
  SyntheticSubject s;
  const Vec3 radii{0.16, 0.27, 0.13};
  s.truth = icosphere(6);
  for (Vec3& p : s.truth.positions) p = ellipsoid_point(p, radii, true);
  const PointCloud clean = scan_from_mesh(s.truth);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_int_distribution<size_t> pick(0, clean.positions.size() - 1);
  // Holes: 5 % of the points, removed in 5 discs around random points.
  std::vector<bool> drop(clean.positions.size(), false);
  const size_t target_drop = clean.positions.size() / 20;
  size_t dropped = 0;
  for (int h = 0; h < 5; ++h) {
    const Vec3 c = clean.positions[pick(rng)];
    std::vector<std::pair<double, size_t>> by_d;
    for (size_t j = 0; j < clean.positions.size(); ++j)
      by_d.push_back({squared_norm(clean.positions[j] - c), j});
    std::partial_sort(by_d.begin(), by_d.begin() + static_cast<std::ptrdiff_t>(target_drop / 5),
                      by_d.end());
    for (size_t a = 0; a < target_drop / 5; ++a)
      if (!drop[by_d[a].second]) {
        drop[by_d[a].second] = true;
        ++dropped;
      }
  }
  for (size_t j = 0; j < clean.positions.size(); ++j) {
    if (drop[j]) continue;
    s.scan.positions.push_back(clean.positions[j] + 0.001 * Vec3{g(rng), g(rng), g(rng)});
    s.scan.normals.push_back(clean.normals[j]);
  }
  return s;
}

TEST(FitSynthetic, NoisyScanWithHolesWithinTwoMillimetres) {
  const SyntheticSubject subject = make_subject(3);
  TriangleMesh tmpl = icosphere(4);
  for (Vec3& p : tmpl.positions) p = ellipsoid_point(p, {0.15, 0.25, 0.14}, false);
  auto r = fit(tmpl, subject.scan, FitSettings{});
  ASSERT_TRUE(r.ok()) << r.status();
  const DirectionalDistance d = surface_to_surface(r->mesh, subject.truth);
  const DirectionalDistance d0 = surface_to_surface(tmpl, subject.truth);
  const MeshQuality& q = r->report.output_quality;
  std::printf(
      "synthetic ellipsoid: %zu scan points; fitted-to-truth mean %.3f mm RMS %.3f mm "
      "(template %.3f mm); flips %d, min angle %.2f deg (template %.2f), %d iterations, "
      "%.3f s, %s\n",
      subject.scan.positions.size(), 1000 * d.mean_m, 1000 * d.rms_m, 1000 * d0.mean_m,
      q.flipped_triangles, q.min_angle_deg, r->report.input_quality.min_angle_deg,
      r->report.iterations, r->report.total_seconds, r->report.message.c_str());
  EXPECT_LE(d.mean_m, 0.002) << "the fitted mesh must lie within 2 mm mean of the clean truth";
  EXPECT_EQ(q.flipped_triangles, 0) << "the fit must not fold triangles";
  EXPECT_GE(q.min_angle_deg, 0.5 * r->report.input_quality.min_angle_deg)
      << "the minimum angle must stay above half the template's";
  EXPECT_FALSE(r->report.poor_fit) << r->report.poor_fit_reason;
}

TEST(FitRobustness, FarScanGivesPoorFitReport) {
  TriangleMesh tmpl = icosphere(3, 0.2);
  PointCloud far = scan_from_mesh(icosphere(5, 0.2, {25, 0, 0}));
  auto r = fit(tmpl, far, FitSettings{});
  ASSERT_TRUE(r.ok()) << "a far scan is a report, not an error: " << r.status();
  EXPECT_TRUE(r->report.poor_fit) << "a scan 25 m away must be reported as a poor fit";
  for (const Vec3& p : r->mesh.positions) ASSERT_TRUE(is_finite(p)) << "positions must stay finite";
}

TEST(FitRobustness, PointCloudWithoutNormalsAndOutliers) {
  const SyntheticSubject subject = make_subject(5);
  PointCloud cloud;
  cloud.positions = subject.scan.positions;  // no normals: estimated inside
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int o = 0; o < 2000; ++o) cloud.positions.push_back({u(rng), u(rng), u(rng)});
  TriangleMesh tmpl = icosphere(4);
  for (Vec3& p : tmpl.positions) p = ellipsoid_point(p, {0.15, 0.25, 0.14}, false);
  auto r = fit(tmpl, cloud, FitSettings{});
  ASSERT_TRUE(r.ok()) << r.status();
  const DirectionalDistance d = surface_to_surface(r->mesh, subject.truth);
  std::printf("no normals + 2000 outliers: fitted-to-truth mean %.3f mm, flips %d\n",
              1000 * d.mean_m, r->report.output_quality.flipped_triangles);
  EXPECT_LE(d.mean_m, 0.004) << "outliers and estimated normals must not wreck the fit";
}

TEST(FitRobustness, CancellationReturnsPartialResult) {
  const SyntheticSubject subject = make_subject(4);
  TriangleMesh tmpl = icosphere(3);
  for (Vec3& p : tmpl.positions) p = ellipsoid_point(p, {0.15, 0.25, 0.14}, false);
  std::stop_source stop;
  int events = 0;
  StageControl control{.on_progress =
                           [&](const ProgressEvent& e) {
                             ++events;
                             if (e.fraction > 0.3) stop.request_stop();
                           },
                       .stop = stop.get_token()};
  auto r = fit(tmpl, subject.scan, FitSettings{}, control);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->report.termination, FitTermination::kCancelled) << "the stop token must end the fit";
  EXPECT_GT(events, 0) << "progress must be reported";
  EXPECT_EQ(r->mesh.vertex_count(), tmpl.vertex_count()) << "the partial mesh keeps its topology";
}

TEST(FitRobustness, RejectsEmptyInputs) {
  TriangleMesh tmpl = icosphere(2);
  EXPECT_FALSE(fit(tmpl, PointCloud{}, FitSettings{}).ok()) << "an empty scan is an error";
  EXPECT_FALSE(fit(TriangleMesh{}, scan_from_mesh(tmpl), FitSettings{}).ok())
      << "an empty model is an error";
  FitSettings bad;
  bad.k_nearest = -3;
  EXPECT_FALSE(fit(tmpl, scan_from_mesh(tmpl), bad).ok()) << "invalid settings are an error";
}

}  // namespace
}  // namespace scanrig
