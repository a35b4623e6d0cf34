#pragma once
// A walk cycle made from the skeleton's own DOFs, for the avatar files to carry a clip every
// glTF client can play (pipeline/export.h; docs/pipeline.md, "export"): the hips swing forward
// and back in opposition, the knee of the leg swinging forward bends, the arms swing against the
// legs with the elbows a little bent. It walks in place and loops: its last frame is its first.
// Not motion capture: `scanrig animate` retargets a BVH clip for that (animate/retarget.h).
//
//   SCANRIG_ASSIGN_OR_RETURN(const GaitCycle walk, gait_cycle(skeleton, {}));
//   // walk.poses: frames + 1 poses, walk.frame_time_s apart
#include <vector>

#include "core/status.h"
#include "model/skeleton.h"

namespace scanrig {

struct GaitCycleSettings {
  double period_s = 1.2;            ///< one stride: each leg forward once
  int frames = 24;                  ///< keys per cycle (the closing key repeats the first)
  double hip_swing_rad = 0.35;      ///< hip flexion amplitude, forward and back (20 degrees)
  double knee_bend_rad = 0.5;       ///< knee flexion of the leg at the middle of its swing
  double shoulder_swing_rad = 0.3;  ///< shoulder flexion amplitude, against the same-side leg
  double elbow_bend_rad = 0.25;     ///< elbow flexion of an arm hanging straight down
  double elbow_swing_rad = 0.1;     ///< more elbow flexion as the arm swings forward, less back

  Status validate() const;
};

struct GaitCycle {
  double frame_time_s = 0;
  std::vector<Pose> poses;  ///< frames + 1, the rest pose with the walk's DOFs set
};

/// The cycle on `skeleton`, each angle clamped to its DOF's bounds. Errors: invalid settings, a
/// skeleton without the hip, knee, shoulder or elbow flexion DOFs (named in the message).
StatusOr<GaitCycle> gait_cycle(const Skeleton& skeleton, const GaitCycleSettings& settings = {});

}  // namespace scanrig
