#pragma once
// The articulated control skeleton (paper Eq. 1-3; docs/pipeline.md, "register") as plain data.
//
// 16 articulated joints plus the root, with H-Anim names. Joint j drives one bone (segment), so
// joints and bones share indices: joint kLElbow drives the left forearm. Local frames coincide
// with the global frame in the default (rest) pose, so every axis below is in rest-pose world
// coordinates (Y up, the subject faces +Z, the subject's left is +X).
//
// Length model (a deliberate refinement of Eq. 3): each joint belongs to one of 9 symmetric
// length groups with a scale s_g = length_g / rest_length_g. A child joint's offset from its
// parent is stretched by the parent's scale *along the parent segment's axis*:
//   S_b = I + (s_g(b) - 1) a_b a_b^T,
//   p_c = p_b + G_b * S_b * (o_c - o_b),         G_c = G_b * exp([omega_c]x),
// and a skinned vertex is  x_i = sum_b w_ib (p_b + G_b * S_b * (x0_i - o_b)).
// Where the offset lies along the axis this is exactly Eq. 3 (l_parent * delta). Applying the
// same stretch to the bone's own vertices keeps a lengthened limb's skin on the limb instead of
// tearing it across the blend zone, and keeps the limb's girth.
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/vec.h"

namespace scanrig {

enum JointId : int {
  kRoot = 0,           // humanoid_root: 3 rotation + 3 translation
  kVl1,                // lumbar vertebra: 3
  kSkullbase,          // neck: 3
  kLSternoclavicular,  // 2
  kLShoulder,          // 3
  kLElbow,             // 1
  kLWrist,             // 2
  kRSternoclavicular,
  kRShoulder,
  kRElbow,
  kRWrist,
  kLHip,    // 3
  kLKnee,   // 1
  kLAnkle,  // 1
  kRHip,
  kRKnee,
  kRAnkle,
  kJointCount
};

enum LengthGroup : int {
  kSpine = 0,  // pelvis and torso: root -> vl1 -> skullbase
  kHead,       // skullbase -> head_top
  kClavicle,   // sternoclavicular -> shoulder
  kUpperArm,   // shoulder -> elbow
  kForearm,    // elbow -> wrist
  kHand,       // wrist -> hand tip
  kThigh,      // hip -> knee
  kShank,      // knee -> ankle
  kFoot,       // ankle -> toe tip
  kLengthGroupCount
};

/// H-Anim joint name ("l_elbow") and segment name ("l_forearm") of a joint / bone.
std::string_view joint_name(int joint);
std::string_view segment_name(int joint);
std::string_view length_group_name(int group);
/// The joint with this H-Anim name, or -1.
int joint_by_name(std::string_view name);
/// The paper's tree (section 3.1): the parent of a joint (-1 for the root and for an invalid
/// joint) and the length group of the segment it drives. Every template uses this tree.
int humanoid_parent(int joint);
int humanoid_length_group(int joint);

/// One rotational degree of freedom: the joint rotation is exp([sum_k theta_k axis_k]x).
struct DofSpec {
  std::string name;         ///< "l_elbow.flexion"
  Vec3 axis{1, 0, 0};       ///< unit, rest-pose world frame
  double lower_rad = -3.2;  ///< bounds on theta, relative to the rest pose
  double upper_rad = 3.2;
};

struct JointSpec {
  int parent = -1;             ///< -1 for the root
  Vec3 rest_position;          ///< o_j, the joint centre in the rest pose (m)
  std::vector<DofSpec> dofs;   ///< 3 (root, vl1, skullbase, shoulders, hips), 2, or 1
  int length_group = kSpine;   ///< group of the segment this joint drives
  Vec3 segment_axis{0, 1, 0};  ///< a_j: unit direction of the driven segment in the rest pose
};

struct LengthGroupSpec {
  double rest_length_m = 0.1;  ///< the template's own length (mean of left and right)
  double lower_m = 0.05;       ///< bounds on the subject's length
  double upper_m = 0.2;
};

/// An end point carried by a bone that is not a joint: head_top, l/r_hand_tip, l/r_toe_tip.
struct SiteSpec {
  std::string name;
  int joint = kRoot;  ///< the bone that carries it
  Vec3 rest_position;
};

struct Skeleton {
  std::array<JointSpec, kJointCount> joints;
  std::array<LengthGroupSpec, kLengthGroupCount> length_groups;
  std::vector<SiteSpec> sites;
  double max_root_translation_m = 100.0;  ///< bound on |t_root| per axis

  /// Total rotational DOFs (35 for the paper's skeleton) and the offset of joint j's first DOF
  /// in Pose::dofs.
  int dof_count() const;
  int dof_offset(int joint) const;
};

/// Checks parents precede children, DOF counts match the paper's table (root 3, vl1 3,
/// skullbase 3, sternoclavicular 2, shoulder 3, elbow 1, wrist 2, hip 3, knee 1, ankle 1), axes
/// are unit, bounds ordered and containing 0, lengths positive with the rest length in bounds.
Status validate_skeleton(const Skeleton& skeleton);

/// The pose parameters. The optimiser's flat vector is
///   [root_translation (3) | dofs (dof_count) | lengths_m (9)].
struct Pose {
  Vec3 root_translation;                              ///< m, added to the root's rest position
  std::vector<double> dofs;                           ///< rad, Skeleton::dof_count() entries
  std::array<double, kLengthGroupCount> lengths_m{};  ///< the 9 segment lengths

  /// The rest pose: zero rotation and translation, the template's rest lengths.
  static Pose rest(const Skeleton& skeleton);
  int parameter_count() const { return 3 + static_cast<int>(dofs.size()) + kLengthGroupCount; }
  std::vector<double> to_vector() const;
  static Pose from_vector(const Skeleton& skeleton, const std::vector<double>& v);
};

/// Lower and upper bounds of every entry of the flat parameter vector (Pose::to_vector order).
void parameter_bounds(const Skeleton& skeleton, std::vector<double>* lower,
                      std::vector<double>* upper);

/// Checks every parameter of the pose is finite and within the skeleton's bounds; the message
/// names the offending DOF or length ("l_elbow.flexion = 3.5 rad is above its bound 2.6").
Status check_pose_in_bounds(const Skeleton& skeleton, const Pose& pose);

}  // namespace scanrig
