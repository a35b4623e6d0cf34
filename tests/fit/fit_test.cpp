// The fit stage (paper section 4.2): settings, Fig. 7 on real head scans, synthetic subjects
// with ground truth, robustness (far scans, no normals, cancellation).
#include "fit/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fit/fit_test_support.h"
#include "support/test_data.h"

namespace scanrig {
namespace {

using namespace fit_testing;

// Developer knob: FIT_SET="lambda=2,k_nearest=16" overrides settings (no effect when unset).
void apply_overrides(FitSettings& s) {
  const char* env = std::getenv("FIT_SET");
  if (!env) return;
  std::string all(env);
  size_t pos = 0;
  while (pos < all.size()) {
    size_t end = all.find(',', pos);
    if (end == std::string::npos) end = all.size();
    const std::string kv = all.substr(pos, end - pos);
    const size_t eq = kv.find('=');
    const std::string k = kv.substr(0, eq);
    const double v = std::stod(kv.substr(eq + 1));
    if (k == "lambda") s.lambda = v;
    if (k == "k_nearest") s.k_nearest = static_cast<int>(v);
    if (k == "step_size") s.step_size = v;
    if (k == "annealing_rate") s.annealing_rate = v;
    if (k == "slack_distance_factor") s.slack_distance_factor = v;
    if (k == "sinkhorn_iterations") s.sinkhorn_iterations = static_cast<int>(v);
    if (k == "convergence_fraction") s.convergence_fraction = v;
    if (k == "coarse_to_fine") s.coarse_to_fine = v != 0;
    if (k == "coverage") s.coverage = v != 0;
    if (k == "max_iterations_per_temperature")
      s.max_iterations_per_temperature = static_cast<int>(v);
    if (k == "max_iterations") s.max_iterations = static_cast<int>(v);
    pos = end + 1;
  }
}

void print_temperatures(const FitReport& r) {
  std::printf("  T_init %.3g, levels %d, spacing %.4f, setup %.3f s\n", r.initial_temperature_m2,
              r.scan_levels, r.scan_spacing_m, r.setup_seconds);
  for (const FitTemperatureReport& t : r.temperatures) {
    std::printf(
        "  T %10.3g it %3d conv %d data %10.4g shape %10.4g entropy %10.4g step %9.3g "
        "matched %.3f spacing %.4f\n",
        t.temperature_m2, t.iterations, t.converged ? 1 : 0, t.data_energy_m2, t.shape_energy_m2,
        t.entropy_term_m2, t.largest_step_m, t.matched_fraction, t.scan_spacing_m);
  }
}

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
TEST(FitFig7, SphereToHeadsRpmBeatsIcp) {
  SCANRIG_SHARED_DATA_OR_SKIP(data);
  std::printf("\nFig. 7: icosphere (2562 vertices) to head scans; scan-to-mesh distances, mm\n");
  std::printf("%-22s %-5s %8s %8s %8s %6s %6s %8s %6s %7s\n", "scan", "mode", "mean", "rms", "max",
              "flips", "degen", "minang", "iters", "time_s");
  for (const char* name : {"lee_perry_smith_head.obj", "nefertiti_lowres.obj"}) {
    TriangleMesh scan_mesh;
    ASSERT_TRUE(read_obj((data / "scans_heads" / name).string(), scan_mesh)) << name;
    // Nefertiti is in millimetres (about 495 units tall, scans_heads/SOURCES.md); the fit works
    // in metres with T_final = (1 mm)^2.
    if (std::string(name).rfind("nefertiti", 0) == 0)
      for (Vec3& p : scan_mesh.positions) p = 0.001 * p;
    const PointCloud scan = scan_from_mesh(scan_mesh);
    const Bounds b = bounds_of(scan.positions);
    const Vec3 half = 0.5 * b.size();
    const TriangleMesh sphere = icosphere(4, std::max({half.x, half.y, half.z}), b.center());
    double rms_by_mode[3] = {0, 0, 0};
    for (FitMode mode : {FitMode::kIcp, FitMode::kConstrainedIcp, FitMode::kRpm}) {
      FitSettings settings;
      settings.mode = mode;
      apply_overrides(settings);
      auto r = fit(sphere, scan, settings);
      ASSERT_TRUE(r.ok()) << r.status();
      const DistanceSummary d = points_to_surface(scan.positions, r->mesh);
      const MeshQuality& q = r->report.output_quality;
      std::printf("%-22s %-5s %8.3f %8.3f %8.3f %6d %6d %8.2f %6d %7.3f\n", name,
                  fit_mode_name(mode), 1000 * d.mean, 1000 * d.rms, 1000 * d.max,
                  q.flipped_triangles, q.degenerate_triangles, q.min_angle_deg,
                  r->report.iterations, r->report.total_seconds);
      rms_by_mode[static_cast<int>(mode)] = d.rms;
      if (std::getenv("FIT_VERBOSE")) print_temperatures(r->report);
      if (std::getenv("FIT_REGIONS")) {
        // Scan-to-mesh RMS in 5 horizontal slabs (bottom to top) and 2 depth halves.
        SurfaceDistance sd(r->mesh);
        double sum[10] = {}, cnt[10] = {};
        for (const Vec3& p : scan.positions) {
          const int slab = std::clamp(static_cast<int>(5 * (p.y - b.min.y) / b.size().y), 0, 4);
          const int half_z = p.z > b.center().z ? 1 : 0;
          const double dd = sd.distance_to(p);
          sum[slab * 2 + half_z] += dd * dd;
          cnt[slab * 2 + half_z] += 1;
        }
        for (int s = 0; s < 10; ++s)
          std::printf(" [y%d z%d] %6.2f", s / 2, s % 2,
                      1000 * std::sqrt(sum[s] / std::max(1.0, cnt[s])));
        std::printf("\n");
      }
      if (mode == FitMode::kRpm) {
        EXPECT_EQ(q.flipped_triangles, 0) << name << ": RPM must not fold triangles";
        EXPECT_EQ(q.degenerate_triangles, 0) << name << ": RPM must not degenerate triangles";
      }
    }
    EXPECT_LT(rms_by_mode[0], 1e9);
    EXPECT_LT(rms_by_mode[static_cast<int>(FitMode::kRpm)],
              rms_by_mode[static_cast<int>(FitMode::kIcp)])
        << name << ": RPM must have a lower scan-to-mesh RMS than ICP";
    EXPECT_LT(rms_by_mode[static_cast<int>(FitMode::kRpm)],
              rms_by_mode[static_cast<int>(FitMode::kConstrainedIcp)])
        << name << ": RPM must have a lower scan-to-mesh RMS than constrained ICP";
  }
}

}  // namespace
}  // namespace scanrig
