#pragma once
// Retargeting a BVH clip onto the control skeleton (paper 6.2: "the control skeleton is driven
// from motion capture data"; model/skeleton.h for the skeleton).
//
// The clip's skeleton differs from ours in joint count, names, proportions, units, facing and
// rest pose (CMU rigs stand in a T-pose, ours in an A-pose). Method, per frame, walking our
// joints from the root down:
//  1. World alignment W (a rotation): the clip's rest-pose left-hip-minus-right-hip direction
//     maps to our +X (the subject's left), the file's +Y to our +Y; forward follows.
//  2. Target global rotation of our joint j: the global rotation Q of its mapped clip joint,
//     expressed in our frame (W Q W^T), times the rest-pose reconciliation R(a_j -> W d0)
//     (the smallest rotation taking our rest bone direction a_j onto the clip's rest bone
//     direction d0), then swung so that our bone points exactly along the clip's bone at this
//     frame (which also absorbs clip bones that span several of its joints). Twist comes from Q.
//  3. Local rotation relative to our already solved parent, projected onto the joint's DOFs
//     (3 DOFs: the axis-angle vector in the DOF basis; 1-2 DOFs: a small Gauss-Newton fit of the
//     bone direction with a weak pull towards the full rotation), clamped to the DOF bounds.
//  4. Root translation: the clip root's horizontal travel scaled by the leg-length ratio; its
//     height scaled the same way above the clip's lowest ankle (the ground).
//  5. Steps no larger than the clip's: the swing onto the clip's bones, the hinge limbs' twist
//     solve and the DOF bounds can make a joint turn a little more between two frames than any
//     joint of the clip ever does (a fraction of a degree on the CMU walks), which reads as a
//     jolt. A frame whose largest joint step from the previous output frame exceeds the clip's
//     largest over the output frames has its DOFs moved towards the previous frame's, just far
//     enough (bisection on the blend); the next frames catch up where the clip moves slower.
#include <array>
#include <string>
#include <vector>

#include "animate/bvh.h"
#include "core/status.h"
#include "model/skeleton.h"

namespace scanrig {

/// Where one of our joints takes its motion from in a clip. Names are BVH joint names; each
/// field lists alternatives, the first present in the clip is used.
struct JointSource {
  std::vector<std::string> rotation;  ///< the clip joint whose global rotation drives ours
  /// The clip's bone direction for our segment: from -> to (both joint origins). Empty `to`:
  /// rotation transfer only (the clip's and our rest poses are assumed to agree for it).
  std::vector<std::string> from, to;
};

/// A name map from a family of BVH rigs to our 17 joints.
struct RigMap {
  std::string name;  ///< "hanim", "cmu", "cmu-daz", "makehuman-1.0", "makehuman-default"
  std::array<JointSource, kJointCount> joints;
  /// The root's direction is the hip line (right -> left hip), not the pelvis' up axis:
  /// pelvis bones are short and exporters place them arbitrarily.
  std::vector<std::string> left_hip, right_hip, left_knee, left_ankle, right_ankle;
};

/// The built-in maps: H-Anim (our own joint names, humanoid_root ... r_ankle), CMU
/// (MotionBuilder-friendly names: Hips, LHipJoint, LeftUpLeg, ...), CMU Daz/Poser-style (hip,
/// abdomen, chest, lThigh, ...), MakeHuman 1.0 (Root, Spine1-3, UpArm_L,
/// ...) and the MakeHuman default rig (root, spine05..01, upperarm01.L, ...).
const std::vector<RigMap>& builtin_rig_maps();

/// The first built-in map whose every name resolves in `clip`; otherwise NotFound listing, for
/// the closest map, the joints the clip lacks ("the BVH has no joint 'LeftForeArm' ...").
StatusOr<RigMap> detect_rig(const BvhClip& clip);

struct RetargetSettings {
  /// "" = detect from the joint names (detect_rig), or the name of a built-in map.
  std::string rig;
  /// Segment lengths of the subject (m; Pose::lengths_m); empty = the skeleton's rest lengths.
  /// They set the root height and the leg-length ratio that scales the root's travel.
  std::vector<double> lengths_m;
  /// Keep the root's horizontal position at the rest position (treadmill); height still moves.
  bool in_place = false;
  /// Weight of the full-rotation pull against the bone-direction fit for 1-2 DOF joints: small
  /// keeps the bone direction exact, larger keeps more of the clip's twist.
  double twist_weight = 0.1;
  /// Drop the leading frames that are the rig's reference pose and the jump out of it rather
  /// than motion (reference_lead_in_frames): a looping player would snap to them every loop.
  /// Only with first_frame = 0; a given first frame is taken as it is.
  bool drop_reference_frame = true;
  int first_frame = 0;
  int frame_count = -1;  ///< -1 = to the end of the clip
  int frame_step = 1;    ///< use every n-th frame (120 Hz clips for a 30 Hz preview: 4)
  /// Keep every frame-to-frame joint step within the clip's own largest (step 5 above).
  bool limit_steps_to_clip = true;

  Status validate() const;
};

struct RetargetReport {
  std::string rig;
  int frames = 0;
  double frame_time_s = 0;  ///< of the output (clip frame time * frame_step)
  double leg_scale = 1;     ///< our leg length / the clip's, in m per clip unit
  /// Leading frames skipped as the reference pose and the jump out of it (drop_reference_frame).
  int dropped_reference_frames = 0;
  /// The clip's largest frame-to-frame change of any joint over the output frames
  /// (bvh_frame_change_rad at frame_step), rad, and how many output frames were moved towards
  /// their predecessor to stay within it (limit_steps_to_clip).
  double clip_max_step_rad = 0;
  int limited_frames = 0;
  /// Per joint: largest angle (rad) between our posed bone and the clip's bone over the frames
  /// (DOF limits and 1-2 DOF joints make it non-zero), and how many frames hit a bound.
  std::array<double, kJointCount> max_direction_error_rad{};
  std::array<int, kJointCount> clamped_frames{};
  /// Per joint: the mean of that angle over the frames.
  std::array<double, kJointCount> mean_direction_error_rad{};
};

struct RetargetResult {
  std::vector<Pose> poses;  ///< one per output frame, within the skeleton's bounds
  RetargetReport report;
};

/// Retargets `clip` onto `skeleton`. Errors: invalid settings, a clip whose joints no map
/// covers, a rest pose where the hips coincide, frames out of range.
StatusOr<RetargetResult> retarget(const BvhClip& clip, const Skeleton& skeleton,
                                  const RetargetSettings& settings = {});

/// Global rotations of every joint of `skeleton` for a pose (rotation part of the forward
/// kinematics of model/skeleton.h: G_c = G_parent exp([sum theta_k axis_k]x)).
std::array<Mat3, kJointCount> global_rotations(const Skeleton& skeleton, const Pose& pose);

/// The largest change of any joint's global rotation between two poses, rad.
double max_joint_step_rad(const Skeleton& skeleton, const Pose& a, const Pose& b);

}  // namespace scanrig
