// Registration benchmark: seeded synthetic subjects per template, the acceptance
// figures and the time per registration. Run: build/tests/bench/register_bench [subjects]
//
// Subjects come from tests/register/register_support.h: a random pose (any orientation, joints
// within 70 % of their ranges), lengths within +-15 %, the landmarks of the posed template, and
// a face that differs from the template's by up to 8 mm per coordinate.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "model/kinematics.h"
#include "model/makehuman_import.h"
#include "model/mannequin.h"
#include "register/register.h"
#include "register/register_support.h"
#include "support/test_data.h"

namespace {

using namespace scanrig;
using Clock = std::chrono::steady_clock;

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

struct Row {
  std::string name;
  int subjects = 0, failures = 0;
  double worst_joint_rms_mm = 0, median_angle_deg = 0, worst_facial_mm = 0;
  double noise3d_rms_mm = 0, noise_axis_rms_mm = 0;
  std::vector<double> times_ms;
  double mean_iterations = 0;
  double init_ms = 0, solve_ms = 0, warp_ms = 0;
};

Row run(const std::string& name, const Template& t, int n) {
  Row row;
  row.name = name;
  row.subjects = n;
  std::vector<double> angles;
  double sq3d = 0, sq_axis = 0;
  int iterations = 0;
  for (int i = 0; i < n; ++i) {
    const uint32_t seed = 1000 + i;
    const auto exact = testing::make_subject(t, seed);
    const auto t0 = Clock::now();
    const auto r = register_to_landmarks(t, exact.landmarks);
    row.times_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (!r.ok()) {
      ++row.failures;
      std::fprintf(stderr, "%s seed %u: %s\n", name.c_str(), seed,
                   std::string(r.status().message()).c_str());
      continue;
    }
    iterations += r->report.iterations;
    row.init_ms += r->report.time_init_ms / n;
    row.solve_ms += r->report.time_solve_ms / n;
    row.warp_ms += r->report.time_warp_ms / n;
    const auto acc = testing::measure(t, exact, *r);
    row.worst_joint_rms_mm = std::max(row.worst_joint_rms_mm, acc.joint_landmark_rms_mm);
    row.worst_facial_mm = std::max(row.worst_facial_mm, acc.facial_max_mm);
    angles.insert(angles.end(), acc.joint_angle_errors_deg.begin(),
                  acc.joint_angle_errors_deg.end());
    for (int axis = 0; axis < 2; ++axis) {
      const double sigma = axis == 0 ? 0.005 / std::sqrt(3.0) : 0.005;
      const auto noisy = testing::make_subject(t, seed + 50000, sigma);
      const auto rn = register_to_landmarks(t, noisy.landmarks);
      if (!rn.ok()) {
        ++row.failures;
        continue;
      }
      const double e = testing::measure(t, noisy, *rn).joint_position_rms_mm;
      (axis == 0 ? sq3d : sq_axis) += e * e;
    }
  }
  row.median_angle_deg = testing::median(angles);
  row.noise3d_rms_mm = std::sqrt(sq3d / n);
  row.noise_axis_rms_mm = std::sqrt(sq_axis / n);
  row.mean_iterations = static_cast<double>(iterations) / n;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::max(1, std::atoi(argv[1])) : 25;
  std::vector<std::pair<std::string, Template>> templates;
  templates.emplace_back("fixture", testing::make_fixture_template());
  templates.emplace_back("mannequin", make_mannequin());
  if (const auto dir = testing::shared_data_dir()) {
    auto mh = import_makehuman((*dir / "base_model").string());
    if (mh.ok()) {
      templates.emplace_back("makehuman", *std::move(mh));
    } else {
      std::fprintf(stderr, "makehuman: %s\n", std::string(mh.status().message()).c_str());
    }
  } else {
    std::fprintf(stderr, "../shared/data absent: no makehuman row\n");
  }

  std::printf(
      "register_bench: %d seeded subjects per template (exact, 5 mm 3D-RMS noise, "
      "sigma 5 mm per axis)\n\n",
      n);
  std::printf("%-10s %5s %5s %10s %10s %10s %11s %11s %9s %9s %9s %6s %20s\n", "template", "subj",
              "fail", "jointRMS", "medAngle", "facialMax", "noise3D", "noiseAxis", "t_med", "t_p90",
              "t_max", "iters", "init/solve/warp");
  std::printf("%-10s %5s %5s %10s %10s %10s %11s %11s %9s %9s %9s %6s %20s\n", "", "", "",
              "mm(max)", "deg", "mm", "jointRMS mm", "jointRMS mm", "ms", "ms", "ms", "mean",
              "ms (mean)");
  for (const auto& [name, t] : templates) {
    const Row r = run(name, t, n);
    std::printf(
        "%-10s %5d %5d %10.4f %10.4f %10.5f %11.3f %11.3f %9.2f %9.2f %9.2f %6.1f "
        "%6.2f/%5.2f/%5.2f\n",
        r.name.c_str(), r.subjects, r.failures, r.worst_joint_rms_mm, r.median_angle_deg,
        r.worst_facial_mm, r.noise3d_rms_mm, r.noise_axis_rms_mm, percentile(r.times_ms, 0.5),
        percentile(r.times_ms, 0.9), percentile(r.times_ms, 1.0), r.mean_iterations, r.init_ms,
        r.solve_ms, r.warp_ms);
  }

  // Ray landmarks: the medial surface of a mannequin scan (its control mesh posed), 1 cm voxels.
  const Template& m = templates[1].second;
  auto subject = testing::make_subject(m, 77);
  subject.truth = Pose::rest(m.skeleton);
  for (const LandmarkDefinition& d : m.landmarks) {
    subject.landmarks.points[d.name] = landmark_model_position(m, d, subject.truth);
  }
  const TriangleMesh scan = pose_mesh(m.skeleton, m.mesh, subject.truth);
  LandmarkSet set = subject.landmarks;
  for (const char* name : {"l_knee", "r_knee", "l_elbow", "r_elbow"}) {
    const Vec3 p = set.points.at(name);
    set.points.erase(name);
    set.rays[name] = {p + Vec3{0, 0, 2}, {0, 0, -1}};
  }
  const auto r = register_to_landmarks(m, set, {.mesh = &scan});
  if (r.ok()) {
    std::printf(
        "\nrays (mannequin scan, %d triangles, 4 ray landmarks): medial surface %d voxels "
        "of %.3f m, rays %.1f ms, total %.1f ms\n",
        scan.face_count(), r->report.medial_voxel_count, r->report.voxel_size_m,
        r->report.time_rays_ms, r->report.time_total_ms);
  } else {
    std::printf("\nrays: %s\n", std::string(r.status().message()).c_str());
  }
  return 0;
}
