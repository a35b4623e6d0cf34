#include "animate/humanoid_names.h"

#include "model/skeleton.h"

namespace scanrig {
namespace {

// In JointId order.
constexpr HumanoidBoneNames kNames[kJointCount] = {
    {"mixamorig:Hips", "Hips", "hips"},
    {"mixamorig:Spine", "Spine", "spine"},
    {"mixamorig:Head", "Head", "head"},
    {"mixamorig:LeftShoulder", "LeftShoulder", "leftShoulder"},
    {"mixamorig:LeftArm", "LeftUpperArm", "leftUpperArm"},
    {"mixamorig:LeftForeArm", "LeftLowerArm", "leftLowerArm"},
    {"mixamorig:LeftHand", "LeftHand", "leftHand"},
    {"mixamorig:RightShoulder", "RightShoulder", "rightShoulder"},
    {"mixamorig:RightArm", "RightUpperArm", "rightUpperArm"},
    {"mixamorig:RightForeArm", "RightLowerArm", "rightLowerArm"},
    {"mixamorig:RightHand", "RightHand", "rightHand"},
    {"mixamorig:LeftUpLeg", "LeftUpperLeg", "leftUpperLeg"},
    {"mixamorig:LeftLeg", "LeftLowerLeg", "leftLowerLeg"},
    {"mixamorig:LeftFoot", "LeftFoot", "leftFoot"},
    {"mixamorig:RightUpLeg", "RightUpperLeg", "rightUpperLeg"},
    {"mixamorig:RightLeg", "RightLowerLeg", "rightLowerLeg"},
    {"mixamorig:RightFoot", "RightFoot", "rightFoot"},
};

}  // namespace

HumanoidBoneNames humanoid_bone_names(int joint) {
  if (joint < 0 || joint >= kJointCount) return {};
  return kNames[joint];
}

}  // namespace scanrig
