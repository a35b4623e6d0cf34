// Time to make a synthetic subject per size (up to the 500k triangles of a real scan), with
// and without the scanner degradations. Prints a table; run by hand:
//   build/tests/bench/synth_bench
#include <chrono>
#include <cstdio>
#include <ctime>

#include "model/mannequin.h"
#include "synth/synth.h"

int main() {
  using namespace scanrig;
  const auto t0 = std::chrono::steady_clock::now();
  const Template t = make_mannequin();
  const double tmpl_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("mannequin: %d vertices, %d faces, %.3f s\n\n", t.mesh.vertex_count(),
              t.mesh.face_count(), tmpl_s);
  // CPU seconds beside wall seconds: on a shared machine the wall clock measures the load.
  std::printf(
      "| target triangles | degraded | clean triangles | scan triangles | wall s | CPU s |\n");
  std::printf("|---|---|---|---|---|---|\n");
  for (const long long target : {100'000LL, 250'000LL, 500'000LL, 1'000'000LL}) {
    for (const bool degraded : {false, true}) {
      SynthSettings s;
      s.seed = 7;
      s.target_triangles = target;
      if (degraded) {
        s.noise_mm = 1;
        s.hole_fraction = 0.05;
        s.outlier_fraction = 0.01;
        s.landmark_noise_mm = 5;
      }
      const std::clock_t c0 = std::clock();
      const auto subject = make_subject(t, s);
      const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
      if (!subject.ok()) {
        std::printf("error: %s\n", std::string(subject.status().message()).c_str());
        return 1;
      }
      std::printf("| %lld | %s | %lld | %lld | %.3f | %.3f |\n", target, degraded ? "yes" : "no",
                  static_cast<long long>(subject->report.clean_triangles),
                  static_cast<long long>(subject->report.scan_triangles), subject->report.seconds,
                  cpu);
    }
  }
  return 0;
}
