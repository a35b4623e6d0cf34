// Benchmarks of the fit stage (paper section 4). Prints tables; never run by ctest.
//
//   fit_bench pair                 the Zenobia pair of ../shared/data/pairs (README): every mode
//                                  in-process, mean/RMS surface distance source -> target over
//                                  200k area-uniform samples (exact point-triangle distance)
//   fit_bench distance FITTED.ply  the same measure for a mesh written by `scanrig fit`, so the
//                                  whole-process run can be timed on its own (/usr/bin/time)
//   fit_bench MODE key=value ...   any of the above with settings overridden (see main)
//   fit_bench speed                a 1.5k-vertex control mesh to a 250k-point scan: wall time and
//                                  peak RSS (getrusage)
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "fit/fit.h"
#include "fit/fit_test_support.h"

using namespace scanrig;
using namespace scanrig::fit_testing;

namespace {

std::string data_dir() {
  if (const char* env = std::getenv("SCANRIG_SHARED_DATA"); env && *env) return env;
  return SCANRIG_SHARED_DATA_DIR;
}

// CPU time of the process (user + sys, all threads): on a loaded shared machine the wall time
// also counts other jobs' time slices.
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss is KiB on Linux
}

bool load_pair(TriangleMesh& source, TriangleMesh& target) {
  const std::string d = data_dir();
  if (!read_any(d + "/pairs/pair_zenobia_source.ply", source) ||
      !read_any(d + "/scans_fullbody/zenobia_figure.ply", target)) {
    std::fprintf(stderr, "fit_bench: cannot read the Zenobia pair under %s\n", d.c_str());
    return false;
  }
  return true;
}

DirectionalDistance surface_distance(const TriangleMesh& fitted, const TriangleMesh& target) {
  return surface_to_surface(fitted, target, 200000);
}

// Settings overrides from the command line ("lambda=2 tangential_weight=0.1"), for trying
// alternatives to the defaults on the same data. Unknown keys are an error.
std::vector<std::pair<std::string, double>> g_overrides;

bool apply_overrides(FitSettings& s) {
  for (const auto& [k, v] : g_overrides) {
    if (k == "lambda")
      s.lambda = v;
    else if (k == "final_lambda_fraction")
      s.final_lambda_fraction = v;
    else if (k == "tangential_weight")
      s.tangential_weight = v;
    else if (k == "k_nearest")
      s.k_nearest = static_cast<int>(v);
    else if (k == "step_size")
      s.step_size = v;
    else if (k == "annealing_rate")
      s.annealing_rate = v;
    else if (k == "convergence_fraction")
      s.convergence_fraction = v;
    else if (k == "slack_distance_factor")
      s.slack_distance_factor = v;
    else if (k == "sinkhorn_iterations")
      s.sinkhorn_iterations = static_cast<int>(v);
    else if (k == "min_angle_fraction")
      s.min_angle_fraction = v;
    else if (k == "surface_refine_iterations")
      s.surface_refine_iterations = static_cast<int>(v);
    else if (k == "final_temperature_m2")
      s.final_temperature_m2 = v;
    else if (k == "threads")
      s.threads = static_cast<int>(v);
    else {
      std::fprintf(stderr, "fit_bench: unknown setting '%s'\n", k.c_str());
      return false;
    }
  }
  return true;
}

int bench_pair() {
  TriangleMesh source, target;
  if (!load_pair(source, target)) return 1;
  const PointCloud scan = scan_from_mesh(target);
  const DirectionalDistance before = surface_distance(source, target);
  std::printf("Zenobia pair: source %d vertices / %d faces, target %d vertices / %d faces\n",
              source.vertex_count(), source.face_count(), target.vertex_count(),
              target.face_count());
  std::printf("%-6s %9s %9s %7s %7s %8s %6s %9s %9s %9s\n", "mode", "mean_mm", "rms_mm", "flips",
              "degen", "minang", "iters", "wall_s", "cpu_s", "setup_s");
  std::printf("%-6s %9.3f %9.3f %7s %7s %8s %6s %9s %9s %9s\n", "input", 1000 * before.mean_m,
              1000 * before.rms_m, "-", "-", "-", "-", "-", "-", "-");
  for (FitMode mode : {FitMode::kIcp, FitMode::kConstrainedIcp, FitMode::kRpm}) {
    FitSettings s;
    s.mode = mode;
    if (!apply_overrides(s)) return 2;
    const double cpu0 = cpu_seconds();
    auto r = fit(source, scan, s);
    const double cpu = cpu_seconds() - cpu0;
    if (!r.ok()) {
      std::fprintf(stderr, "fit failed: %s\n", std::string(r.status().message()).c_str());
      return 1;
    }
    const DirectionalDistance d = surface_distance(r->mesh, target);
    const MeshQuality& q = r->report.output_quality;
    std::printf("%-6s %9.3f %9.3f %7d %7d %8.2f %6d %9.3f %9.3f %9.3f\n", fit_mode_name(mode),
                1000 * d.mean_m, 1000 * d.rms_m, q.flipped_triangles, q.degenerate_triangles,
                q.min_angle_deg, r->report.iterations, r->report.total_seconds, cpu,
                r->report.setup_seconds);
  }
  std::printf(
      "references: Fast_RNRR 1.94 mm mean (0.17 s), AMM_NRR 2.25-2.64 mm (0.25 s); "
      "the source mesh's own floor 1.73 mm\n");
  return 0;
}

int bench_distance(const std::string& fitted_path) {
  TriangleMesh source, target, fitted;
  if (!load_pair(source, target)) return 1;
  if (!read_any(fitted_path, fitted)) {
    std::fprintf(stderr, "fit_bench: cannot read %s\n", fitted_path.c_str());
    return 1;
  }
  const DirectionalDistance d = surface_distance(fitted, target);
  const MeshQuality q = measure_mesh_quality(fitted, source);
  std::printf(
      "%s: mean %.3f mm, RMS %.3f mm, max %.3f mm; flipped %d, reversed vs source %d, "
      "degenerate %d, min angle %.2f deg (source %.2f)\n",
      fitted_path.c_str(), 1000 * d.mean_m, 1000 * d.rms_m, 1000 * d.max_m, q.flipped_triangles,
      q.reversed_vs_reference, q.degenerate_triangles, q.min_angle_deg,
      measure_mesh_quality(source, source).min_angle_deg);
  return 0;
}

int bench_speed() {
  TriangleMesh source, target;
  if (!load_pair(source, target)) return 1;
  // 250k area-uniform samples of the statue with their faces' normals: a dense scan.
  PointCloud scan;
  {
    std::vector<double> cdf(target.faces.size());
    double total = 0;
    for (size_t f = 0; f < target.faces.size(); ++f) {
      const Face& t = target.faces[f];
      total += 0.5 * norm(cross(target.positions[t[1]] - target.positions[t[0]],
                                target.positions[t[2]] - target.positions[t[0]]));
      cdf[f] = total;
    }
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    for (int s = 0; s < 250000; ++s) {
      const size_t f =
          std::min(target.faces.size() - 1,
                   static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), u(rng) * total) -
                                       cdf.begin()));
      const Face& t = target.faces[f];
      double a = u(rng), b = u(rng);
      if (a + b > 1) {
        a = 1 - a;
        b = 1 - b;
      }
      const Vec3 p0 = target.positions[t[0]], e1 = target.positions[t[1]] - p0,
                 e2 = target.positions[t[2]] - p0;
      scan.positions.push_back(p0 + a * e1 + b * e2);
      scan.normals.push_back(normalized(cross(e1, e2)));
    }
  }
  const double rss_before = peak_rss_mib();
  std::printf("speed: control mesh %d vertices, scan %zu points\n", source.vertex_count(),
              scan.positions.size());
  std::printf("%-6s %8s %9s %9s %9s %6s %11s %9s %12s\n", "mode", "threads", "wall_s", "cpu_s",
              "setup_s", "iters", "mean_v2s_mm", "flips", "peak_rss_MiB");
  for (int threads : {1, 2}) {
    FitSettings s;
    if (!apply_overrides(s)) return 2;
    s.threads = threads;
    const double cpu0 = cpu_seconds();
    auto r = fit(source, scan, s);
    const double cpu = cpu_seconds() - cpu0;
    if (!r.ok()) {
      std::fprintf(stderr, "fit failed: %s\n", std::string(r.status().message()).c_str());
      return 1;
    }
    std::printf("%-6s %8d %9.3f %9.3f %9.3f %6d %11.3f %9d %12.1f\n", "rpm", threads,
                r->report.total_seconds, cpu, r->report.setup_seconds, r->report.iterations,
                1000 * r->report.final_distances.mean_m, r->report.output_quality.flipped_triangles,
                peak_rss_mib());
  }
  std::printf("(peak RSS before the fits, with the scan in memory: %.1f MiB)\n", rss_before);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "pair";
  for (int a = 2; a < argc; ++a) {
    const std::string kv = argv[a];
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) continue;
    g_overrides.emplace_back(kv.substr(0, eq), std::atof(kv.c_str() + eq + 1));
  }
  if (what == "pair") return bench_pair();
  if (what == "distance" && argc > 2) return bench_distance(argv[2]);
  if (what == "speed") return bench_speed();
  if (what == "pairfit") {  // the RPM fit alone, for profiling
    TriangleMesh source, target;
    if (!load_pair(source, target)) return 1;
    const PointCloud scan = scan_from_mesh(target);
    for (int rep = 0; rep < 5; ++rep) {
      FitSettings s;
      if (!apply_overrides(s)) return 2;
      const double cpu0 = cpu_seconds();
      auto r = fit(source, scan, s);
      if (!r.ok()) return 1;
      std::printf(
          "rpm fit %.3f s wall, %.3f s CPU (setup %.3f s, surface refinement %d iterations over "
          "%d points %.3f s), %d iterations, %d levels, T_init %.3g\n",
          r->report.total_seconds, cpu_seconds() - cpu0, r->report.setup_seconds,
          r->report.surface_refine_iterations, r->report.surface_refine_points,
          r->report.surface_refine_seconds, r->report.iterations, r->report.scan_levels,
          r->report.initial_temperature_m2);
      if (rep == 0)
        for (const FitTemperatureReport& t : r->report.temperatures)
          std::printf("  T %9.3g it %3d conv %d step %8.3g matched %.3f spacing %.4f\n",
                      t.temperature_m2, t.iterations, t.converged ? 1 : 0, t.largest_step_m,
                      t.matched_fraction, t.scan_spacing_m);
    }
    return 0;
  }
  std::fprintf(stderr, "usage: fit_bench pair | distance FITTED.ply | speed\n");
  return 2;
}
