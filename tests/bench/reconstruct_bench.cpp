// Benchmark of reconstruction (paper section 5 end): levels 0-4 from a ~1100-vertex control
// mesh and a 2048 x 2048 displacement image (L4 ~ 280k vertices). Target: L0-L4 <= 0.5 s.
// Also the adaptive mesh at the default settings and to the default triangle budget.
//   build-*/tests/bench/reconstruct_bench
#include <chrono>
#include <cstdio>
#include <ctime>

#include "map/map_scan.h"
#include "map/procedural.h"
#include "reconstruct/reconstruct.h"

using namespace scanrig;

int main() {
  const TriangleMesh control = testing::make_uv_sphere(0.4, 48, 24);
  const TriangleMesh scan = testing::make_detailed_sphere_scan(0.4, 500, 250);
  auto mapped = map_scan(control, scan, MapSettings{});
  if (!mapped.ok()) return 1;
  std::printf("control: %d vertices; image %d x %d\n\n", control.vertex_count(),
              mapped->image.width, mapped->image.height);
  for (int run = 0; run < 2; ++run) {
    std::printf("| level | vertices | triangles | wall s | CPU s |\n|---|---|---|---|---|\n");
    double total_wall = 0, total_cpu = 0;
    for (int level = 0; level <= 4; ++level) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::clock_t c0 = std::clock();
      auto r = reconstruct_level(control, mapped->image, level);
      const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!r.ok()) return 1;
      total_wall += wall;
      total_cpu += cpu;
      std::printf("| L%d | %d | %d | %.3f | %.3f |\n", level, r->mesh.vertex_count(),
                  r->mesh.face_count(), wall, cpu);
    }
    std::printf("| L0-L4 | | | %.3f | %.3f |\n\n", total_wall, total_cpu);
  }
  // The default target, then one so fine that the triangle budget ends the refinement (as on a
  // full-body scan: 300k triangles).
  for (const double target_m : {AdaptiveSettings{}.target_error_m, 1e-6}) {
    AdaptiveSettings settings;
    settings.target_error_m = target_m;
    AdaptiveReport report;
    const std::clock_t c0 = std::clock();
    auto ad = reconstruct_adaptive(control, mapped->image, settings, &report);
    if (!ad.ok()) return 1;
    std::printf(
        "adaptive (target %.4f mm): %lld triangles, %lld vertices, %s, %.3f s wall, %.3f s CPU\n",
        target_m * 1e3, static_cast<long long>(report.triangles),
        static_cast<long long>(report.vertices), report.termination.c_str(), report.seconds,
        static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
  }
  return 0;
}
