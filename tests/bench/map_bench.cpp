// Benchmark of the map stage (paper section 5): a 250k-triangle scan mapped over a
// ~1100-vertex control mesh into a 2048 x 2048 displacement image. Target: <= 1 s.
//   build-*/tests/bench/map_bench
#include <cstdio>
#include <ctime>

#include "map/map_scan.h"
#include "map/procedural.h"

using namespace scanrig;

int main() {
  const TriangleMesh control = testing::make_uv_sphere(0.4, 48, 24);
  const TriangleMesh scan = testing::make_detailed_sphere_scan(0.4, 500, 250);
  std::printf("control: %d vertices %d triangles; scan: %d vertices %d triangles\n\n",
              control.vertex_count(), control.face_count(), scan.vertex_count(), scan.face_count());
  std::printf(
      "| threads | resolution | index s | mapping s | raster s | fill s | total s (wall) | "
      "process CPU s | covered %% | seam splits |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (int threads : {1, 2}) {
    for (int run = 0; run < 2; ++run) {
      MapSettings s;
      s.threads = threads;
      const std::clock_t c0 = std::clock();
      auto r = map_scan(control, scan, s);
      const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      if (!r.ok()) {
        std::printf("failed: %s\n", std::string(r.status().message()).c_str());
        return 1;
      }
      const MapReport& m = r->report;
      std::printf("| %d | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %lld |\n", threads,
                  s.resolution, m.seconds_index, m.seconds_mapping, m.seconds_raster,
                  m.seconds_fill, m.seconds_total, cpu, 100 * m.covered_fraction,
                  static_cast<long long>(m.seam_split_triangles));
    }
  }
  return 0;
}
