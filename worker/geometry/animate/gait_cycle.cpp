#include "animate/gait_cycle.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

// Index into Pose::dofs of the DOF called `name`, and its spec.
struct DofRef {
  int index = -1;
  const DofSpec* spec = nullptr;
};

StatusOr<DofRef> find_dof(const Skeleton& skeleton, const std::string& name) {
  for (int j = 0; j < kJointCount; ++j) {
    const std::vector<DofSpec>& dofs = skeleton.joints[j].dofs;
    for (size_t d = 0; d < dofs.size(); ++d) {
      if (dofs[d].name == name)
        return DofRef{skeleton.dof_offset(j) + static_cast<int>(d), &dofs[d]};
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("the skeleton has no DOF ", name,
                   " (a walk cycle needs hip, knee, shoulder and elbow flexion)"));
}

}  // namespace

Status GaitCycleSettings::validate() const {
  if (!(period_s > 0.1 && period_s < 60)) {
    return absl::InvalidArgumentError(
        absl::StrCat("a walk cycle's period must be in (0.1, 60) s, got ", period_s));
  }
  if (frames < 4 || frames > 10'000) {
    return absl::InvalidArgumentError(
        absl::StrCat("a walk cycle needs 4 to 10000 frames, got ", frames));
  }
  for (const double a :
       {hip_swing_rad, knee_bend_rad, shoulder_swing_rad, elbow_bend_rad, elbow_swing_rad}) {
    if (!(std::abs(a) <= 3.2)) {
      return absl::InvalidArgumentError(
          absl::StrCat("a walk cycle's angles must be within +-3.2 rad, got ", a));
    }
  }
  return absl::OkStatus();
}

StatusOr<GaitCycle> gait_cycle(const Skeleton& skeleton, const GaitCycleSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  struct Side {
    DofRef hip, knee, shoulder, elbow;
    double sign;  // the left leg swings forward first
  };
  Side sides[2];
  for (int s = 0; s < 2; ++s) {
    const std::string p = s == 0 ? "l_" : "r_";
    SCANRIG_ASSIGN_OR_RETURN(sides[s].hip, find_dof(skeleton, p + "hip.flexion"));
    SCANRIG_ASSIGN_OR_RETURN(sides[s].knee, find_dof(skeleton, p + "knee.flexion"));
    SCANRIG_ASSIGN_OR_RETURN(sides[s].shoulder, find_dof(skeleton, p + "shoulder.flexion"));
    SCANRIG_ASSIGN_OR_RETURN(sides[s].elbow, find_dof(skeleton, p + "elbow.flexion"));
    sides[s].sign = s == 0 ? 1.0 : -1.0;
  }
  GaitCycle cycle;
  cycle.frame_time_s = settings.period_s / settings.frames;
  const Pose rest = Pose::rest(skeleton);
  for (int f = 0; f <= settings.frames; ++f) {
    // The closing frame is the first one exactly, so the clip loops without a jump.
    const double phase = 2 * M_PI * (f % settings.frames) / settings.frames;
    Pose pose = rest;
    auto set = [&](const DofRef& dof, double value) {
      pose.dofs[dof.index] = std::clamp(value, dof.spec->lower_rad, dof.spec->upper_rad);
    };
    for (const Side& side : sides) {
      // Hip flexion follows sin: the leg moves forward while cos > 0, and bends its knee then.
      const double swing = side.sign * std::sin(phase);
      const double forward = side.sign * std::cos(phase);
      set(side.hip, settings.hip_swing_rad * swing);
      set(side.knee, 0.5 * settings.knee_bend_rad * (1 + forward));
      set(side.shoulder, -settings.shoulder_swing_rad * swing);
      set(side.elbow, settings.elbow_bend_rad - settings.elbow_swing_rad * swing);
    }
    cycle.poses.push_back(std::move(pose));
  }
  return cycle;
}

}  // namespace scanrig
