#pragma once
// Our 17 H-Anim joints under the names game engines and avatar formats look for, so that an
// exported avatar needs no hand-mapping: Mixamo's rig ("mixamorig:" prefix), Unity's Humanoid
// avatar (HumanBodyBones) and VRM 1.0's humanoid (VRMC_vrm humanBones). Left and right are the
// subject's own, as in all three. The spine is one segment (root -> vl1 -> skullbase), so the
// optional Chest / UpperChest / Neck bones are absent and skullbase, the joint the head turns
// about, is Head; every bone the three formats require is present.
#include <string_view>

namespace scanrig {

struct HumanoidBoneNames {
  std::string_view mixamo;  ///< e.g. "mixamorig:LeftForeArm"
  std::string_view unity;   ///< e.g. "LeftLowerArm"
  std::string_view vrm;     ///< e.g. "leftLowerArm"
};

/// The names of joint `joint` (JointId); empty names for an index outside the skeleton.
HumanoidBoneNames humanoid_bone_names(int joint);

}  // namespace scanrig
