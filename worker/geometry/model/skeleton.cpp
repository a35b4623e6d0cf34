#include "model/skeleton.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

struct JointTable {
  std::string_view joint;
  std::string_view segment;
  int parent;
  int dof_count;
  int length_group;
};

// The paper's skeleton (section 3.1): H-Anim joint and segment names, the tree, the DOF count
// of each joint and the length group of the segment it drives.
constexpr std::array<JointTable, kJointCount> kJoints{{
    {"humanoid_root", "pelvis", -1, 3, kSpine},
    {"vl1", "l1", kRoot, 3, kSpine},
    {"skullbase", "skull", kVl1, 3, kHead},
    {"l_sternoclavicular", "l_clavicle", kVl1, 2, kClavicle},
    {"l_shoulder", "l_upperarm", kLSternoclavicular, 3, kUpperArm},
    {"l_elbow", "l_forearm", kLShoulder, 1, kForearm},
    {"l_wrist", "l_hand", kLElbow, 2, kHand},
    {"r_sternoclavicular", "r_clavicle", kVl1, 2, kClavicle},
    {"r_shoulder", "r_upperarm", kRSternoclavicular, 3, kUpperArm},
    {"r_elbow", "r_forearm", kRShoulder, 1, kForearm},
    {"r_wrist", "r_hand", kRElbow, 2, kHand},
    {"l_hip", "l_thigh", kRoot, 3, kThigh},
    {"l_knee", "l_calf", kLHip, 1, kShank},
    {"l_ankle", "l_hindfoot", kLKnee, 1, kFoot},
    {"r_hip", "r_thigh", kRoot, 3, kThigh},
    {"r_knee", "r_calf", kRHip, 1, kShank},
    {"r_ankle", "r_hindfoot", kRKnee, 1, kFoot},
}};

constexpr std::array<std::string_view, kLengthGroupCount> kLengthGroupNames{
    "spine", "head", "clavicle", "upper_arm", "forearm", "hand", "thigh", "shank", "foot"};

bool is_unit(Vec3 v) { return is_finite(v) && std::abs(norm(v) - 1.0) < 1e-6; }

std::string vec_str(Vec3 v) { return absl::StrCat("(", v.x, ", ", v.y, ", ", v.z, ")"); }

}  // namespace

std::string_view joint_name(int joint) {
  if (joint < 0 || joint >= kJointCount) return "invalid_joint";
  return kJoints[joint].joint;
}

int humanoid_parent(int joint) {
  if (joint < 0 || joint >= kJointCount) return -1;
  return kJoints[joint].parent;
}

int humanoid_length_group(int joint) {
  if (joint < 0 || joint >= kJointCount) return -1;
  return kJoints[joint].length_group;
}

std::string_view segment_name(int joint) {
  if (joint < 0 || joint >= kJointCount) return "invalid_segment";
  return kJoints[joint].segment;
}

std::string_view length_group_name(int group) {
  if (group < 0 || group >= kLengthGroupCount) return "invalid_length_group";
  return kLengthGroupNames[group];
}

int joint_by_name(std::string_view name) {
  for (int j = 0; j < kJointCount; ++j) {
    if (kJoints[j].joint == name) return j;
  }
  return -1;
}

int Skeleton::dof_count() const {
  int n = 0;
  for (const JointSpec& j : joints) n += static_cast<int>(j.dofs.size());
  return n;
}

int Skeleton::dof_offset(int joint) const {
  int n = 0;
  for (int j = 0; j < joint && j < kJointCount; ++j) n += static_cast<int>(joints[j].dofs.size());
  return n;
}

Status validate_skeleton(const Skeleton& skeleton) {
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& spec = skeleton.joints[j];
    const std::string name(joint_name(j));
    if (spec.parent != kJoints[j].parent) {
      return absl::InvalidArgumentError(absl::StrCat(
          "joint ", name, " has parent ", spec.parent, " (",
          spec.parent < 0 ? "none" : std::string(joint_name(spec.parent)), "), expected ",
          kJoints[j].parent < 0 ? "none" : std::string(joint_name(kJoints[j].parent))));
    }
    if (!is_finite(spec.rest_position)) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint ", name, " has a non-finite rest position"));
    }
    if (static_cast<int>(spec.dofs.size()) != kJoints[j].dof_count) {
      return absl::InvalidArgumentError(absl::StrCat("joint ", name, " has ", spec.dofs.size(),
                                                     " degrees of freedom, the paper's skeleton "
                                                     "has ",
                                                     kJoints[j].dof_count));
    }
    if (spec.length_group != kJoints[j].length_group) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint ", name, " drives a segment of length group ",
                       std::string(length_group_name(spec.length_group)), ", expected ",
                       std::string(length_group_name(kJoints[j].length_group))));
    }
    if (!is_unit(spec.segment_axis)) {
      return absl::InvalidArgumentError(absl::StrCat("joint ", name, " has segment axis ",
                                                     vec_str(spec.segment_axis),
                                                     " which is not a unit vector"));
    }
    for (size_t k = 0; k < spec.dofs.size(); ++k) {
      const DofSpec& dof = spec.dofs[k];
      const std::string dof_name = dof.name.empty() ? absl::StrCat(name, ".dof", k) : dof.name;
      if (!is_unit(dof.axis)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "DOF ", dof_name, " has axis ", vec_str(dof.axis), " which is not a unit vector"));
      }
      if (!std::isfinite(dof.lower_rad) || !std::isfinite(dof.upper_rad) ||
          !(dof.lower_rad <= 0.0) || !(dof.upper_rad >= 0.0) || !(dof.lower_rad < dof.upper_rad)) {
        return absl::InvalidArgumentError(absl::StrCat("DOF ", dof_name, " has bounds [",
                                                       dof.lower_rad, ", ", dof.upper_rad,
                                                       "] rad: they must be finite, ordered "
                                                       "and contain the rest pose 0"));
      }
    }
    // Several DOFs of one joint share an exponential map, so their axes must be independent.
    if (spec.dofs.size() >= 2) {
      const Vec3 c = cross(spec.dofs[0].axis, spec.dofs[1].axis);
      const double det3 = spec.dofs.size() == 3 ? dot(c, spec.dofs[2].axis) : norm(c);
      if (std::abs(det3) < 1e-3) {
        return absl::InvalidArgumentError(
            absl::StrCat("joint ", name, " has linearly dependent DOF axes"));
      }
    }
  }
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& lg = skeleton.length_groups[g];
    if (!std::isfinite(lg.rest_length_m) || !std::isfinite(lg.lower_m) ||
        !std::isfinite(lg.upper_m) || !(lg.lower_m > 0.0) || !(lg.lower_m <= lg.rest_length_m) ||
        !(lg.rest_length_m <= lg.upper_m)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "length group ", std::string(length_group_name(g)), " has rest length ", lg.rest_length_m,
          " m and bounds [", lg.lower_m, ", ", lg.upper_m,
          "] m: they must be positive and finite with the rest length within the bounds"));
    }
  }
  for (const SiteSpec& site : skeleton.sites) {
    if (site.joint < 0 || site.joint >= kJointCount) {
      return absl::InvalidArgumentError(absl::StrCat("site ", site.name, " is carried by joint ",
                                                     site.joint, " which does not exist"));
    }
    if (!is_finite(site.rest_position)) {
      return absl::InvalidArgumentError(
          absl::StrCat("site ", site.name, " has a non-finite rest position"));
    }
  }
  if (!std::isfinite(skeleton.max_root_translation_m) || !(skeleton.max_root_translation_m > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_root_translation_m is ", skeleton.max_root_translation_m, ", it must be positive"));
  }
  return absl::OkStatus();
}

Pose Pose::rest(const Skeleton& skeleton) {
  Pose pose;
  pose.dofs.assign(skeleton.dof_count(), 0.0);
  for (int g = 0; g < kLengthGroupCount; ++g) {
    pose.lengths_m[g] = skeleton.length_groups[g].rest_length_m;
  }
  return pose;
}

std::vector<double> Pose::to_vector() const {
  std::vector<double> v;
  v.reserve(parameter_count());
  v.push_back(root_translation.x);
  v.push_back(root_translation.y);
  v.push_back(root_translation.z);
  v.insert(v.end(), dofs.begin(), dofs.end());
  v.insert(v.end(), lengths_m.begin(), lengths_m.end());
  return v;
}

Pose Pose::from_vector(const Skeleton& skeleton, const std::vector<double>& v) {
  Pose pose;
  const int n = skeleton.dof_count();
  // A short vector is a programmer error; fill what is there so the result stays defined.
  auto at = [&](size_t i) { return i < v.size() ? v[i] : 0.0; };
  pose.root_translation = {at(0), at(1), at(2)};
  pose.dofs.resize(n);
  for (int k = 0; k < n; ++k) pose.dofs[k] = at(3 + k);
  for (int g = 0; g < kLengthGroupCount; ++g) pose.lengths_m[g] = at(3 + n + g);
  return pose;
}

void parameter_bounds(const Skeleton& skeleton, std::vector<double>* lower,
                      std::vector<double>* upper) {
  lower->clear();
  upper->clear();
  for (int i = 0; i < 3; ++i) {
    lower->push_back(-skeleton.max_root_translation_m);
    upper->push_back(skeleton.max_root_translation_m);
  }
  for (const JointSpec& j : skeleton.joints) {
    for (const DofSpec& d : j.dofs) {
      lower->push_back(d.lower_rad);
      upper->push_back(d.upper_rad);
    }
  }
  for (const LengthGroupSpec& g : skeleton.length_groups) {
    lower->push_back(g.lower_m);
    upper->push_back(g.upper_m);
  }
}

Status check_pose_in_bounds(const Skeleton& skeleton, const Pose& pose) {
  if (static_cast<int>(pose.dofs.size()) != skeleton.dof_count()) {
    return absl::InvalidArgumentError(absl::StrCat("pose has ", pose.dofs.size(),
                                                   " joint angles, the skeleton has ",
                                                   skeleton.dof_count(), " DOFs"));
  }
  static constexpr const char* kAxis[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    const double t = pose.root_translation[i];
    if (!std::isfinite(t)) {
      return absl::InvalidArgumentError(
          absl::StrCat("root translation ", kAxis[i], " is not finite"));
    }
    if (std::abs(t) > skeleton.max_root_translation_m) {
      return absl::InvalidArgumentError(absl::StrCat("root translation ", kAxis[i], " = ", t,
                                                     " m is beyond its bound ",
                                                     skeleton.max_root_translation_m, " m"));
    }
  }
  int k = 0;
  for (int j = 0; j < kJointCount; ++j) {
    for (size_t d = 0; d < skeleton.joints[j].dofs.size(); ++d, ++k) {
      const DofSpec& dof = skeleton.joints[j].dofs[d];
      const std::string name =
          dof.name.empty() ? absl::StrCat(std::string(joint_name(j)), ".dof", d) : dof.name;
      const double v = pose.dofs[k];
      if (!std::isfinite(v)) {
        return absl::InvalidArgumentError(absl::StrCat(name, " is not finite"));
      }
      if (v < dof.lower_rad) {
        return absl::InvalidArgumentError(
            absl::StrCat(name, " = ", v, " rad is below its bound ", dof.lower_rad, " rad"));
      }
      if (v > dof.upper_rad) {
        return absl::InvalidArgumentError(
            absl::StrCat(name, " = ", v, " rad is above its bound ", dof.upper_rad, " rad"));
      }
    }
  }
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& spec = skeleton.length_groups[g];
    const double v = pose.lengths_m[g];
    const std::string name = absl::StrCat(std::string(length_group_name(g)), " length");
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat(name, " is not finite"));
    }
    if (v < spec.lower_m) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " = ", v, " m is below its bound ", spec.lower_m, " m"));
    }
    if (v > spec.upper_m) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " = ", v, " m is above its bound ", spec.upper_m, " m"));
    }
  }
  return absl::OkStatus();
}

}  // namespace scanrig
