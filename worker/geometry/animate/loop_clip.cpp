#include "animate/loop_clip.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "animate/retarget.h"

namespace scanrig {

Status LoopSettings::validate() const {
  if (!(blend_s > 0) || !std::isfinite(blend_s)) {
    return absl::InvalidArgumentError("loop blend_s must be positive");
  }
  return absl::OkStatus();
}

StatusOr<LoopReport> make_loop(const Skeleton& skeleton, double frame_time_s,
                               std::vector<Pose>* poses, const LoopSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (!(frame_time_s > 0) || !std::isfinite(frame_time_s)) {
    return absl::InvalidArgumentError("the clip's frame time must be positive");
  }
  std::vector<Pose>& p = *poses;
  const int n = static_cast<int>(p.size());
  if (n < 4) return absl::InvalidArgumentError(absl::StrCat("a loop needs 4 frames, not ", n));
  for (int f = 0; f < n; ++f) {
    if (static_cast<int>(p[f].dofs.size()) != skeleton.dof_count()) {
      return absl::InvalidArgumentError(absl::StrCat("loop: frame ", f, " has ", p[f].dofs.size(),
                                                     " DOFs, the skeleton ", skeleton.dof_count()));
    }
  }
  LoopReport report;
  report.frames_before = n;
  for (int f = 0; f + 1 < n; ++f)
    report.max_step_rad =
        std::max(report.max_step_rad, max_joint_step_rad(skeleton, p[f], p[f + 1]));
  report.seam_step_before_rad = max_joint_step_rad(skeleton, p[n - 1], p[0]);

  // Candidates for the pose that should follow the last kept frame, each costing the largest
  // step it can leave: the step from the last kept frame to it (the seam after the blend) plus
  // the blend's share of its distance to frame 0 (1.5 / B of it). One average step beyond the
  // end; when trimming, frame e itself; and, costing the seam as it is, no change at all (a
  // clip that already loops).
  const auto blend_frames = [&](int end) {
    return std::clamp(static_cast<int>(std::lround(settings.blend_s / frame_time_s)), 1, end / 2);
  };
  const auto cost = [&](const Pose& last, const Pose& after, int end) {
    return max_joint_step_rad(skeleton, last, after) +
           1.5 / blend_frames(end) * max_joint_step_rad(skeleton, after, p[0]);
  };
  Pose next = p[n - 1];
  for (size_t k = 0; k < next.dofs.size(); ++k)
    next.dofs[k] += 0.5 * ((p[1].dofs[k] - p[0].dofs[k]) + (p[n - 1].dofs[k] - p[n - 2].dofs[k]));
  next.root_translation.y += 0.5 * ((p[1].root_translation.y - p[0].root_translation.y) +
                                    (p[n - 1].root_translation.y - p[n - 2].root_translation.y));
  int end = n;
  double best = cost(p[n - 1], next, n);
  if (settings.trim_to_best_match) {
    for (int e = std::max(2, (n + 1) / 2); e < n; ++e) {
      const double c = cost(p[e - 1], p[e], e);
      if (c < best) best = c, end = e;
    }
    if (end < n) next = p[end];
  }
  report.frames = n;
  report.seam_step_after_rad = report.seam_step_before_rad;
  if (report.seam_step_before_rad <= best) return report;  // it loops already
  p.resize(end);
  const int blend = blend_frames(end);
  std::vector<double> d(p[0].dofs.size());
  for (size_t k = 0; k < d.size(); ++k) d[k] = p[0].dofs[k] - next.dofs[k];
  const double dy = p[0].root_translation.y - next.root_translation.y;
  for (int k = 0; k < blend; ++k) {
    const double u = double(k + 1) / blend, s = u * u * (3 - 2 * u);
    Pose& q = p[end - blend + k];
    int m = 0;
    for (const JointSpec& joint : skeleton.joints) {
      for (const DofSpec& dof : joint.dofs) {
        q.dofs[m] = std::clamp(q.dofs[m] + s * d[m], dof.lower_rad, dof.upper_rad);
        ++m;
      }
    }
    q.root_translation.y += s * dy;
  }
  report.frames = end;
  report.blend_frames = blend;
  report.seam_step_after_rad = max_joint_step_rad(skeleton, p[end - 1], p[0]);
  return report;
}

}  // namespace scanrig
