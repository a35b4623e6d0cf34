// Benchmark of the Metro-style evaluation (paper section 6.1): samples per second with 1 and 2
// threads between a 250k-triangle scan and a ~270k-vertex reconstruction, and the convergence
// of mean / RMS with the sample count, and the sequential default's samples, errors and bounds.
//   build-*/tests/bench/metrics_bench
#include <chrono>
#include <cstdio>
#include <string>

#include "map/procedural.h"
#include "metrics/surface_distance.h"

using namespace scanrig;

int main(int argc, char** argv) {
  const bool convergence = !(argc > 1 && std::string(argv[1]) == "--speed-only");
  const TriangleMesh scan = testing::make_detailed_sphere_scan(0.4, 500, 250);   // 250k tris
  const TriangleMesh recon = testing::make_detailed_sphere_scan(0.4, 736, 368);  // ~541k tris
  std::printf("scan: %d vertices %d triangles; reconstruction: %d vertices %d triangles\n\n",
              scan.vertex_count(), scan.face_count(), recon.vertex_count(), recon.face_count());
  std::printf(
      "| threads | samples/direction | build s | query s (wall) | query CPU s | samples/s (wall) | "
      "samples/s per CPU-second |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int threads : {1, 2}) {
    MetricSettings s;
    s.threads = threads;
    s.per_vertex_error = false;
    auto r = evaluate(recon, scan, s);
    if (!r.ok()) {
      std::printf("failed: %s\n", std::string(r.status().message()).c_str());
      return 1;
    }
    const double queries = static_cast<double>(r->forward.samples + r->backward.samples);
    std::printf("| %d | %lld | %.3f | %.3f | %.3f | %.2f M | %.2f M |\n", threads,
                static_cast<long long>(r->samples_per_direction), r->build_seconds,
                r->query_seconds, r->query_cpu_seconds, r->samples_per_second / 1e6,
                queries / std::max(1e-9, r->query_cpu_seconds) / 1e6);
  }

  if (!convergence) return 0;
  std::printf("\nconvergence (reconstruction -> scan), relative to 32M samples, 3 seeds:\n\n");
  MetricSettings ref_settings;
  ref_settings.samples = 32'000'000;
  ref_settings.max_samples = ref_settings.samples;
  ref_settings.both_directions = false;
  ref_settings.per_vertex_error = false;
  ref_settings.seed = 999;
  const auto ref = evaluate(recon, scan, ref_settings);
  if (!ref.ok()) return 1;
  std::printf("| samples | worst mean error %% | worst RMS error %% |\n|---|---|---|\n");
  for (int64_t n : {10'000LL, 100'000LL, 1'000'000LL, 5'000'000LL}) {
    double worst_mean = 0, worst_rms = 0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      MetricSettings s = ref_settings;
      s.samples = n;
      s.seed = seed;
      const auto r = evaluate(recon, scan, s);
      if (!r.ok()) return 1;
      worst_mean = std::max(worst_mean, std::abs(r->forward.mean_m / ref->forward.mean_m - 1));
      worst_rms = std::max(worst_rms, std::abs(r->forward.rms_m / ref->forward.rms_m - 1));
    }
    std::printf("| %lld | %.3f | %.3f |\n", static_cast<long long>(n), 100 * worst_mean,
                100 * worst_rms);
  }
  // The default: rounds until the bound is under the target; the bound beside the real error.
  std::printf("\nsequential default (target %.2f %%), relative to the same reference:\n\n",
              100 * MetricSettings{}.target_relative_error);
  std::printf(
      "| seed | samples | rounds | mean error %% | mean bound %% | RMS error %% | "
      "RMS bound %% |\n|---|---|---|---|---|---|---|\n");
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    MetricSettings s;
    s.both_directions = false;
    s.per_vertex_error = false;
    s.seed = seed;
    const auto r = evaluate(recon, scan, s);
    if (!r.ok()) return 1;
    const DirectionalDistance& d = r->forward;
    std::printf("| %llu | %lld | %d | %.3f | %.3f | %.3f | %.3f |\n",
                static_cast<unsigned long long>(seed), static_cast<long long>(d.samples), d.rounds,
                100 * std::abs(d.mean_m / ref->forward.mean_m - 1), 100 * d.mean_bound_m / d.mean_m,
                100 * std::abs(d.rms_m / ref->forward.rms_m - 1), 100 * d.rms_bound_m / d.rms_m);
  }
  std::printf("\nreference: mean %.4f mm, RMS %.4f mm\n", ref->forward.mean_m * 1e3,
              ref->forward.rms_m * 1e3);
  return 0;
}
