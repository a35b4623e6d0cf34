#pragma once
// A clean loop for a retargeted clip: a looping player goes from the last frame straight back to
// the first, so a clip cut anywhere jumps there (a walk's legs swap sides in one frame).
// make_loop
//  1. picks the pose that should follow the last kept frame: frame e >= n/2 (the clip
//     is then frames 0 .. e-1) or the clip's end extrapolated one average step, whichever leaves
//     the smaller worst step: the step from the last kept frame to it (the seam after the blend)
//     plus the blend's share 1.5 / B of its distance to frame 0 (joint rotations,
//     max_joint_step_rad in retarget.h). A clip whose seam is already smaller is left as it is;
//  2. blends the remaining difference d = pose(0) - next into the last blend_s seconds:
//     frame e-B+k (k = 0 .. B-1) gets s((k+1)/B) d with the smoothstep s(u) = u^2 (3 - 2u), so
//     the last frame is pose(e-1) + d and the step across the seam is the clip's own step
//     next - pose(e-1). The blend adds at most 1.5 |d| / B to any step.
// Joint rotations (Pose::dofs) and the root height are blended; the root's horizontal travel is
// not (it is root motion, which a looping player accumulates; RetargetSettings::in_place pins
// it). DOFs are clamped to the skeleton's bounds after the blend.
//
//   SCANRIG_ASSIGN_OR_RETURN(RetargetResult motion, retarget(clip, skeleton));
//   SCANRIG_ASSIGN_OR_RETURN(LoopReport loop, make_loop(skeleton, motion.report.frame_time_s,
//                                                       &motion.poses));
#include <vector>

#include "animate/retarget.h"
#include "core/status.h"
#include "model/skeleton.h"

namespace scanrig {

struct LoopSettings {
  /// Length of the blend before the seam, s; limited to half the looped clip.
  double blend_s = 0.5;
  /// Consider ending the clip early (step 1); off: keep every frame.
  bool trim_to_best_match = true;

  Status validate() const;
};

struct LoopReport {
  int frames_before = 0;
  int frames = 0;        ///< after trimming
  int blend_frames = 0;  ///< B; 0 when the clip loops already
  /// Largest joint rotation change (rad, global_rotations of any joint) from one frame to the
  /// next within the clip as given, and across the seam (last frame -> first) before and after.
  double max_step_rad = 0;
  double seam_step_before_rad = 0;
  double seam_step_after_rad = 0;
};

/// Makes `poses` (sampled every frame_time_s) loop cleanly, see above. Errors: invalid settings,
/// fewer than 4 frames, poses with the wrong DOF count, a non-positive frame time.
StatusOr<LoopReport> make_loop(const Skeleton& skeleton, double frame_time_s,
                               std::vector<Pose>* poses, const LoopSettings& settings = {});

}  // namespace scanrig
