#include "animate/retarget.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace scanrig {
namespace {

// A printable name for a joint index without depending on skeleton.cpp's tables.
std::string joint_index_name(int j) {
  static const char* const names[kJointCount] = {
      "humanoid_root", "vl1",     "skullbase", "l_sternoclavicular",
      "l_shoulder",    "l_elbow", "l_wrist",   "r_sternoclavicular",
      "r_shoulder",    "r_elbow", "r_wrist",   "l_hip",
      "l_knee",        "l_ankle", "r_hip",     "r_knee",
      "r_ankle"};
  return j >= 0 && j < kJointCount ? names[j] : "?";
}

using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix3d to_eigen(const Mat3& m) {
  Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = m(i, j);
  return r;
}
Mat3 from_eigen(const Matrix3d& m) {
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = m(i, j);
  return r;
}
Vector3d ev(Vec3 v) { return {v.x, v.y, v.z}; }

Matrix3d exp_map(const Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-14) return Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}
Vector3d log_map(const Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

// The smallest rotation taking unit `a` onto unit `b`.
Matrix3d min_rotation(const Vector3d& a, const Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

// Orthonormal frame with first axis along p, second in the plane of p and s.
Matrix3d frame(const Vector3d& p, const Vector3d& s) {
  const Vector3d e0 = p.normalized();
  Vector3d e1 = s - s.dot(e0) * e0;
  if (e1.norm() < 1e-9) e1 = e0.unitOrthogonal();
  e1.normalize();
  Matrix3d f;
  f.col(0) = e0;
  f.col(1) = e1;
  f.col(2) = e0.cross(e1);
  return f;
}

// The 1-DOF middle joint below a limb's base joint, or -1.
int hinge_child(int j) {
  switch (j) {
    case kLShoulder:
      return kLElbow;
    case kRShoulder:
      return kRElbow;
    case kLHip:
      return kLKnee;
    case kRHip:
      return kRKnee;
    default:
      return -1;
  }
}

double angle_between(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The angle of a rotation matrix, rad (the measure bvh_frame_change_rad uses).
double rotation_angle(const Mat3& r) {
  return std::acos(std::clamp(0.5 * (r(0, 0) + r(1, 1) + r(2, 2) - 1.0), -1.0, 1.0));
}

// Resolved joint source: clip joint indices.
struct Source {
  int rotation = -1;
  int from = -1, to = -1;  // to < 0: rotation transfer only
};

int resolve(const BvhClip& clip, const std::vector<std::string>& names,
            std::vector<std::string>* missing) {
  for (const std::string& n : names) {
    if (const int j = clip.find(n); j >= 0) return j;
  }
  if (!names.empty() && missing) missing->push_back(absl::StrJoin(names, "' or '"));
  return -1;
}

JointSource js(std::vector<std::string> rotation, std::vector<std::string> from,
               std::vector<std::string> to) {
  return JointSource{std::move(rotation), std::move(from), std::move(to)};
}

// Builds a map from per-side name patterns: `side(L, "Left%")` style substitution is overkill
// for four rigs, so each map is written out with a helper that mirrors one side.
RigMap make_map(std::string name, const std::array<JointSource, kJointCount>& joints,
                std::vector<std::string> lhip, std::vector<std::string> rhip,
                std::vector<std::string> lknee, std::vector<std::string> lankle,
                std::vector<std::string> rankle) {
  RigMap m;
  m.name = std::move(name);
  m.joints = joints;
  m.left_hip = std::move(lhip);
  m.right_hip = std::move(rhip);
  m.left_knee = std::move(lknee);
  m.left_ankle = std::move(lankle);
  m.right_ankle = std::move(rankle);
  return m;
}

std::vector<RigMap> build_maps() {
  std::vector<RigMap> maps;
  {  // Our own joint names (H-Anim), e.g. a clip exported from this skeleton.
    std::array<JointSource, kJointCount> j;
    static const char* const child[kJointCount] = {
        "vl1",         "skullbase",   "skullbase/End", "l_shoulder", "l_elbow",     "l_wrist",
        "l_wrist/End", "r_shoulder",  "r_elbow",       "r_wrist",    "r_wrist/End", "l_knee",
        "l_ankle",     "l_ankle/End", "r_knee",        "r_ankle",    "r_ankle/End"};
    for (int k = 0; k < kJointCount; ++k) {
      const std::string n = joint_index_name(k);
      j[k] = js({n}, {n}, {child[k]});
    }
    maps.push_back(
        make_map("hanim", j, {"l_hip"}, {"r_hip"}, {"l_knee"}, {"l_ankle"}, {"r_ankle"}));
  }
  {  // CMU, MotionBuilder-friendly names (cgspeed / MakeHuman conversions).
    std::array<JointSource, kJointCount> j;
    j[kRoot] = js({"Hips"}, {"LowerBack", "Hips"}, {"Neck"});
    j[kVl1] = js({"Spine1"}, {"LowerBack", "Spine"}, {"Neck"});
    j[kSkullbase] = js({"Head"}, {"Neck1", "Neck"}, {"Head/End"});
    for (int side = 0; side < 2; ++side) {
      const std::string S = side == 0 ? "Left" : "Right", s = side == 0 ? "L" : "R";
      const int o = side == 0 ? 0 : kRSternoclavicular - kLSternoclavicular;
      const int lo = side == 0 ? 0 : kRHip - kLHip;
      j[kLSternoclavicular + o] = js({S + "Shoulder"}, {S + "Shoulder"}, {S + "Arm"});
      j[kLShoulder + o] = js({S + "Arm"}, {S + "Arm"}, {S + "ForeArm"});
      j[kLElbow + o] = js({S + "ForeArm"}, {S + "ForeArm"}, {S + "Hand"});
      j[kLWrist + o] =
          js({S + "Hand"}, {S + "Hand"},
             {S + "FingerBase/End", S + "HandIndex1", s + "Fingers", S + "FingerBase"});
      j[kLHip + lo] = js({S + "UpLeg"}, {S + "UpLeg"}, {S + "Leg"});
      j[kLKnee + lo] = js({S + "Leg"}, {S + "Leg"}, {S + "Foot"});
      j[kLAnkle + lo] = js({S + "Foot"}, {S + "Foot"}, {S + "ToeBase/End", S + "ToeBase"});
    }
    maps.push_back(make_map("cmu", j, {"LeftUpLeg"}, {"RightUpLeg"}, {"LeftLeg"}, {"LeftFoot"},
                            {"RightFoot"}));
  }
  {  // CMU, Daz/Poser-style names.
    std::array<JointSource, kJointCount> j;
    j[kRoot] = js({"hip"}, {"abdomen"}, {"neck"});
    j[kVl1] = js({"chest"}, {"abdomen"}, {"neck"});
    j[kSkullbase] = js({"head"}, {}, {});
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? "l" : "r";
      const int o = side == 0 ? 0 : kRSternoclavicular - kLSternoclavicular;
      const int lo = side == 0 ? 0 : kRHip - kLHip;
      j[kLSternoclavicular + o] = js({s + "Collar"}, {s + "Collar"}, {s + "Shldr"});
      j[kLShoulder + o] = js({s + "Shldr"}, {s + "Shldr"}, {s + "ForeArm"});
      j[kLElbow + o] = js({s + "ForeArm"}, {s + "ForeArm"}, {s + "Hand"});
      j[kLWrist + o] = js({s + "Hand"}, {s + "Hand"}, {s + "Mid1"});
      j[kLHip + lo] = js({s + "Thigh"}, {s + "Thigh"}, {s + "Shin"});
      j[kLKnee + lo] = js({s + "Shin"}, {s + "Shin"}, {s + "Foot"});
      j[kLAnkle + lo] = js({s + "Foot"}, {s + "Foot"}, {s + "Foot/End"});
    }
    maps.push_back(make_map("cmu-daz", j, {"lThigh"}, {"rThigh"}, {"lShin"}, {"lFoot"}, {"rFoot"}));
  }
  {  // MakeHuman 1.0-era rig (walk and zombie clips).
    std::array<JointSource, kJointCount> j;
    j[kRoot] = js({"Hips"}, {"Spine1"}, {"Neck"});
    j[kVl1] = js({"Spine3"}, {"Spine1"}, {"Neck"});
    j[kSkullbase] = js({"Head"}, {}, {});
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? "_L" : "_R";
      const int o = side == 0 ? 0 : kRSternoclavicular - kLSternoclavicular;
      const int lo = side == 0 ? 0 : kRHip - kLHip;
      j[kLSternoclavicular + o] = js({"Clavicle" + s}, {"Clavicle" + s}, {"UpArm" + s});
      j[kLShoulder + o] = js({"UpArm" + s}, {"UpArm" + s}, {"LoArm" + s});
      j[kLElbow + o] = js({"LoArm" + s}, {"LoArm" + s}, {"Hand" + s});
      j[kLWrist + o] = js({"Hand" + s}, {"Hand" + s}, {"Middle1" + s});
      j[kLHip + lo] = js({"UpLeg" + s}, {"UpLeg" + s}, {"LoLeg" + s});
      j[kLKnee + lo] = js({"LoLeg" + s}, {"LoLeg" + s}, {"Foot" + s});
      j[kLAnkle + lo] = js({"Foot" + s}, {"Foot" + s}, {"Toe" + s});
    }
    maps.push_back(make_map("makehuman-1.0", j, {"UpLeg_L"}, {"UpLeg_R"}, {"LoLeg_L"}, {"Foot_L"},
                            {"Foot_R"}));
  }
  {  // MakeHuman default rig (163 bones).
    std::array<JointSource, kJointCount> j;
    j[kRoot] = js({"root"}, {"spine05"}, {"neck01"});
    j[kVl1] = js({"spine01"}, {"spine04"}, {"neck01"});
    j[kSkullbase] = js({"head"}, {}, {});
    for (int side = 0; side < 2; ++side) {
      const std::string s = side == 0 ? ".L" : ".R";
      const int o = side == 0 ? 0 : kRSternoclavicular - kLSternoclavicular;
      const int lo = side == 0 ? 0 : kRHip - kLHip;
      j[kLSternoclavicular + o] = js({"clavicle" + s}, {"clavicle" + s}, {"upperarm01" + s});
      j[kLShoulder + o] = js({"upperarm01" + s}, {"upperarm01" + s}, {"lowerarm01" + s});
      j[kLElbow + o] = js({"lowerarm01" + s}, {"lowerarm01" + s}, {"wrist" + s});
      j[kLWrist + o] = js({"wrist" + s}, {"wrist" + s}, {"finger3-1" + s});
      j[kLHip + lo] = js({"upperleg01" + s}, {"upperleg01" + s}, {"lowerleg01" + s});
      j[kLKnee + lo] = js({"lowerleg01" + s}, {"lowerleg01" + s}, {"foot" + s});
      j[kLAnkle + lo] = js({"foot" + s}, {"foot" + s}, {"toe3-1" + s});
    }
    maps.push_back(make_map("makehuman-default", j, {"upperleg01.L"}, {"upperleg01.R"},
                            {"lowerleg01.L"}, {"foot.L"}, {"foot.R"}));
  }
  return maps;
}

// Names a map needs, resolved against a clip.
struct ResolvedMap {
  std::array<Source, kJointCount> joints;
  int lhip = -1, rhip = -1, lknee = -1, lankle = -1, rankle = -1;
  std::vector<std::string> missing;
};

ResolvedMap resolve_map(const BvhClip& clip, const RigMap& map) {
  ResolvedMap r;
  for (int j = 0; j < kJointCount; ++j) {
    const JointSource& s = map.joints[j];
    if (s.rotation.empty()) {
      r.missing.push_back(absl::StrCat("(no source for our ", joint_index_name(j), ")"));
      continue;
    }
    r.joints[j].rotation = resolve(clip, s.rotation, &r.missing);
    if (!s.to.empty()) {
      r.joints[j].from = resolve(clip, s.from, &r.missing);
      r.joints[j].to = resolve(clip, s.to, &r.missing);
    }
  }
  r.lhip = resolve(clip, map.left_hip, &r.missing);
  r.rhip = resolve(clip, map.right_hip, &r.missing);
  r.lknee = resolve(clip, map.left_knee, &r.missing);
  r.lankle = resolve(clip, map.left_ankle, &r.missing);
  r.rankle = resolve(clip, map.right_ankle, &r.missing);
  return r;
}

}  // namespace

const std::vector<RigMap>& builtin_rig_maps() {
  static const std::vector<RigMap> maps = build_maps();
  return maps;
}

StatusOr<RigMap> detect_rig(const BvhClip& clip) {
  const RigMap* best = nullptr;
  std::vector<std::string> best_missing;
  for (const RigMap& m : builtin_rig_maps()) {
    ResolvedMap r = resolve_map(clip, m);
    if (r.missing.empty()) return m;
    if (!best || r.missing.size() < best_missing.size()) {
      best = &m;
      best_missing = std::move(r.missing);
    }
  }
  const size_t shown = std::min<size_t>(best_missing.size(), 6);
  std::vector<std::string> names;
  for (const RigMap& m : builtin_rig_maps()) names.push_back(m.name);
  return absl::NotFoundError(absl::StrCat(
      "the BVH's joints match no known rig (", absl::StrJoin(names, ", "), "); closest is '",
      best->name, "', but the clip has no joint '",
      absl::StrJoin(best_missing.begin(), best_missing.begin() + shown, "', '"), "'",
      best_missing.size() > shown ? absl::StrCat(" and ", best_missing.size() - shown, " more")
                                  : ""));
}

Status RetargetSettings::validate() const {
  if (!lengths_m.empty() && lengths_m.size() != kLengthGroupCount) {
    return absl::InvalidArgumentError(
        absl::StrCat("lengths_m must be empty or have ", kLengthGroupCount, " entries"));
  }
  for (double l : lengths_m) {
    if (!(l > 0) || !std::isfinite(l)) {
      return absl::InvalidArgumentError("every length in lengths_m must be positive and finite");
    }
  }
  if (!(twist_weight >= 0) || !std::isfinite(twist_weight)) {
    return absl::InvalidArgumentError("twist_weight must be >= 0");
  }
  if (first_frame < 0) return absl::InvalidArgumentError("first_frame must be >= 0");
  if (frame_step < 1) return absl::InvalidArgumentError("frame_step must be >= 1");
  if (frame_count == 0 || frame_count < -1) {
    return absl::InvalidArgumentError("frame_count must be positive or -1 (to the end)");
  }
  return absl::OkStatus();
}

std::array<Mat3, kJointCount> global_rotations(const Skeleton& skeleton, const Pose& pose) {
  std::array<Mat3, kJointCount> g;
  int offset = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& spec = skeleton.joints[j];
    Vec3 omega;
    for (const DofSpec& d : spec.dofs) {
      omega += pose.dofs[offset++] * d.axis;
    }
    const Mat3 local = from_eigen(exp_map(ev(omega)));
    g[j] = spec.parent < 0 ? local : g[spec.parent] * local;
  }
  return g;
}

double max_joint_step_rad(const Skeleton& skeleton, const Pose& a, const Pose& b) {
  const auto ga = global_rotations(skeleton, a);
  const auto gb = global_rotations(skeleton, b);
  double worst = 0;
  for (int j = 0; j < kJointCount; ++j)
    worst = std::max(worst, rotation_angle(ga[j].transposed() * gb[j]));
  return worst;
}

StatusOr<RetargetResult> retarget(const BvhClip& clip, const Skeleton& skeleton,
                                  const RetargetSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (clip.frame_count < 1 || clip.values.size() != size_t(clip.frame_count) * clip.channel_count) {
    return absl::InvalidArgumentError("the clip has no frames or its values are inconsistent");
  }
  // Our DOF layout (Pose::dofs), computed here so this file needs only the skeleton's data.
  std::array<int, kJointCount> dof_offset{};
  int dof_count = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& spec = skeleton.joints[j];
    if (j > 0 && (spec.parent < 0 || spec.parent >= j)) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton joint ", j, " has parent ", spec.parent, ": parents first"));
    }
    if (spec.dofs.empty() || spec.dofs.size() > 3) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton joint ", joint_index_name(j), " has ", spec.dofs.size(), " DOFs"));
    }
    dof_offset[j] = dof_count;
    dof_count += static_cast<int>(spec.dofs.size());
  }

  RigMap map;
  if (settings.rig.empty()) {
    SCANRIG_ASSIGN_OR_RETURN(map, detect_rig(clip));
  } else {
    const auto& maps = builtin_rig_maps();
    const auto it = std::find_if(maps.begin(), maps.end(),
                                 [&](const RigMap& m) { return m.name == settings.rig; });
    if (it == maps.end()) {
      return absl::NotFoundError(absl::StrCat("no rig map named '", settings.rig, "'"));
    }
    map = *it;
  }
  const ResolvedMap rm = resolve_map(clip, map);
  if (!rm.missing.empty()) {
    return absl::NotFoundError(absl::StrCat("the BVH lacks joints of rig '", map.name, "': '",
                                            absl::StrJoin(rm.missing, "', '"), "'"));
  }

  const int dropped = settings.drop_reference_frame && settings.first_frame == 0
                          ? reference_lead_in_frames(clip)
                          : 0;
  const int first = settings.first_frame + dropped;
  if (first >= clip.frame_count) {
    return absl::InvalidArgumentError(
        absl::StrCat("first_frame ", first, " is past the clip's ", clip.frame_count, " frames"));
  }
  const int available = (clip.frame_count - first + settings.frame_step - 1) / settings.frame_step;
  const int frames =
      settings.frame_count < 0 ? available : std::min(settings.frame_count, available);

  // ---- World alignment and rest-pose reconciliation --------------------------------------
  const BvhFramePose rest = bvh_frame_pose(clip, -1);
  const Vector3d up_file(0, 1, 0);  // BVH convention: Y up in the world the frames play in
  Vector3d left0 = ev(rest.position[rm.lhip] - rest.position[rm.rhip]);
  left0 -= left0.dot(up_file) * up_file;
  if (left0.norm() < 1e-9) {
    return absl::InvalidArgumentError(
        "the clip's rest pose has its hips on top of each other: cannot tell left from right");
  }
  Matrix3d W;  // clip world -> our world
  {
    const Matrix3d clip_axes = frame(left0, up_file);  // columns: left, up, left x up (forward)
    W = clip_axes.transpose();                         // ours: +X left, +Y up, +Z forward
  }
  // Our body frame, built exactly as the clip's below (hip line, hips -> skullbase), so that
  // identical rest poses give identity reconciliations.
  const Vector3d our_left =
      ev(skeleton.joints[kLHip].rest_position - skeleton.joints[kRHip].rest_position);
  const Vector3d our_up =
      ev(skeleton.joints[kSkullbase].rest_position) -
      0.5 * ev(skeleton.joints[kLHip].rest_position + skeleton.joints[kRHip].rest_position);
  const Vector3d our_forward = our_left.cross(our_up).normalized();
  // The clip's body frame at rest (it need not stand upright: the MakeHuman default rig's
  // rest is Z-up and its first frame turns it).
  const Vector3d hips_mid0 = 0.5 * (ev(rest.position[rm.lhip]) + ev(rest.position[rm.rhip]));
  const Source& spine = rm.joints[kVl1];
  const Vector3d body_up0 = W * (ev(rest.position[spine.to]) - hips_mid0);
  const Vector3d body_left0 = W * ev(rest.position[rm.lhip] - rest.position[rm.rhip]);
  const Vector3d body_forward0 = body_left0.cross(body_up0).normalized();

  // Our rest directions: the root's is its hip line; the others their segment axes.
  std::array<Vector3d, kJointCount> our_dir;
  for (int j = 0; j < kJointCount; ++j)
    our_dir[j] = ev(skeleton.joints[j].segment_axis).normalized();
  our_dir[kRoot] =
      ev(skeleton.joints[kLHip].rest_position - skeleton.joints[kRHip].rest_position).normalized();
  auto clip_dir = [&](const BvhFramePose& p, int j) -> Vector3d {
    if (j == kRoot) return W * ev(p.position[rm.lhip] - p.position[rm.rhip]);
    const Source& s = rm.joints[j];
    return W * ev(p.position[s.to] - p.position[s.from]);
  };
  // C_j: our rest frame of bone j -> the clip's rest frame of the mapped bone, both in our
  // world: primary = the bone direction, secondary = the body's forward (or up for bones that
  // point forward, the feet) so that the twist about the bone is reconciled too.
  std::array<Matrix3d, kJointCount> C;
  std::array<bool, kJointCount> has_dir{};
  for (int j = 0; j < kJointCount; ++j) {
    has_dir[j] = j == kRoot || rm.joints[j].to >= 0;
    if (!has_dir[j]) {
      C[j] = frame(body_forward0, body_up0) * frame(our_forward, our_up).transpose();
      continue;
    }
    const Vector3d d0 = clip_dir(rest, j);
    if (d0.norm() < 1e-9) {
      return absl::InvalidArgumentError(
          absl::StrCat("the clip's rest bone for our ", joint_index_name(j), " has zero length"));
    }
    const bool forward_bone = std::abs(our_dir[j].dot(our_forward)) > 0.7;
    const Vector3d ours_sec = j == kRoot ? our_up : (forward_bone ? our_up : our_forward);
    const Vector3d clip_sec = j == kRoot ? body_up0 : (forward_bone ? body_up0 : body_forward0);
    C[j] = frame(d0, clip_sec) * frame(our_dir[j], ours_sec).transpose();
  }

  // ---- Lengths and the root's travel --------------------------------------------------------
  std::array<double, kLengthGroupCount> lengths{};
  for (int g = 0; g < kLengthGroupCount; ++g) {
    lengths[g] = settings.lengths_m.empty() ? skeleton.length_groups[g].rest_length_m
                                            : settings.lengths_m[g];
  }
  const double clip_leg = (ev(rest.position[rm.lknee] - rest.position[rm.lhip])).norm() +
                          (ev(rest.position[rm.lankle] - rest.position[rm.lknee])).norm();
  if (!(clip_leg > 0)) return absl::InvalidArgumentError("the clip's rest leg has zero length");
  const double our_leg = lengths[kThigh] + lengths[kShank];
  const double rest_leg =
      skeleton.length_groups[kThigh].rest_length_m + skeleton.length_groups[kShank].rest_length_m;
  const double scale = our_leg / clip_leg;
  const double root_above_ankle =
      (skeleton.joints[kRoot].rest_position.y - skeleton.joints[kLAnkle].rest_position.y) *
      our_leg / rest_leg;

  std::vector<BvhFramePose> poses_clip(frames);
  double ground = std::numeric_limits<double>::infinity();
  for (int i = 0; i < frames; ++i) {
    poses_clip[i] = bvh_frame_pose(clip, first + i * settings.frame_step);
    for (int a : {rm.lankle, rm.rankle})
      ground = std::min(ground, (W * ev(poses_clip[i].position[a])).y());
  }
  const Vector3d root_start = W * ev(poses_clip[0].position[0]);

  // ---- Per frame: solve our joints top-down -------------------------------------------------
  RetargetResult result;
  RetargetReport& rep = result.report;
  rep.rig = map.name;
  rep.frames = frames;
  rep.frame_time_s = clip.frame_time_s * settings.frame_step;
  rep.leg_scale = scale;
  rep.dropped_reference_frames = dropped;
  for (int i = 0; i + 1 < frames; ++i) {
    const int a = first + i * settings.frame_step;
    rep.clip_max_step_rad =
        std::max(rep.clip_max_step_rad, bvh_frame_change_rad(clip, a, a + settings.frame_step));
  }
  result.poses.reserve(frames);
  const Matrix3d Wt = W.transpose();
  for (int i = 0; i < frames; ++i) {
    const BvhFramePose& p = poses_clip[i];
    Pose pose;
    pose.dofs.assign(dof_count, 0.0);
    pose.lengths_m = lengths;
    std::array<Matrix3d, kJointCount> G;
    std::array<Vector3d, kJointCount> wanted;  // the clip's bone directions (has_dir)
    for (int j = 0; j < kJointCount; ++j) {
      const JointSpec& spec = skeleton.joints[j];
      const Source& s = rm.joints[j];
      Matrix3d target = W * to_eigen(p.rotation[s.rotation]) * Wt * C[j];
      Vector3d want;
      if (has_dir[j]) {
        want = clip_dir(p, j).normalized();
        wanted[j] = want;
        target = min_rotation((target * our_dir[j]).normalized(), want) * target;
      }
      // A limb whose middle joint is a hinge (shoulder-elbow, hip-knee) can only bend in one
      // plane, so the base's twist about its bone is solved so that the hinge can reach the
      // clip's lower bone exactly (two solutions: the one whose bend is within the hinge's
      // bounds, then the one nearest the clip's own twist). Near a straight limb the twist is
      // undetermined: blend back to the clip's.
      if (const int c = hinge_child(j); c >= 0 && has_dir[j] && has_dir[c]) {
        const Vector3d lower = clip_dir(p, c).normalized();
        const Vector3d a = our_dir[j], ac = our_dir[c];
        const DofSpec& hinge = skeleton.joints[c].dofs[0];
        const Vector3d k = ev(hinge.axis).normalized();
        const Vector3d t0 = target.transpose() * lower;  // the lower bone in j's frame
        const Vector3d k_perp = k - k.dot(a) * a, t_perp = t0 - t0.dot(a) * a;
        const double w = std::clamp((t_perp.norm() - 0.05) / 0.15, 0.0, 1.0);
        if (w > 0 && k_perp.norm() > 1e-6) {
          const Vector3d e1 = k_perp.normalized(), e2 = a.cross(e1);
          const double beta = std::atan2(t_perp.dot(e2), t_perp.dot(e1));
          const double gamma = std::clamp(
              (k.dot(ac) - k.dot(a) * t0.dot(a)) / (k_perp.norm() * t_perp.norm()), -1.0, 1.0);
          double best_phi = 0, best_cost = std::numeric_limits<double>::infinity();
          for (const double sign : {1.0, -1.0}) {
            double phi = std::remainder(beta - sign * std::acos(gamma), 2 * M_PI);
            const Vector3d t = exp_map(-phi * a) * t0;
            const Vector3d acp = ac - ac.dot(k) * k, tp = t - t.dot(k) * k;
            const double theta = std::atan2(k.dot(acp.cross(tp)), acp.dot(tp));
            const double outside =
                std::max({0.0, hinge.lower_rad - theta, theta - hinge.upper_rad});
            const double cost = 10.0 * outside + std::abs(phi);
            if (cost < best_cost) {
              best_cost = cost;
              best_phi = phi;
            }
          }
          target = exp_map(w * best_phi * want) * target;
        }
      }
      const Matrix3d parent = spec.parent < 0 ? Matrix3d::Identity() : G[spec.parent];
      const Matrix3d local = parent.transpose() * target;
      const int n = static_cast<int>(spec.dofs.size());
      Eigen::Matrix3Xd A(3, n);
      for (int k = 0; k < n; ++k) A.col(k) = ev(spec.dofs[k].axis);
      Eigen::VectorXd theta(n);
      const Vector3d omega = log_map(local);
      if (n == 3) {
        theta = A.fullPivLu().solve(omega);
      } else if (n == 1) {
        // The angle about the axis that best turns our rest bone onto the wanted direction.
        const Vector3d k = A.col(0).normalized();
        const Vector3d a = our_dir[j], t = has_dir[j] ? (parent.transpose() * want).eval()
                                                      : (local * our_dir[j]).eval();
        const Vector3d ap = a - a.dot(k) * k, tp = t - t.dot(k) * k;
        theta(0) = (ap.norm() < 1e-9 || tp.norm() < 1e-9)
                       ? omega.dot(k)
                       : std::atan2(k.dot(ap.cross(tp)), ap.dot(tp));
      } else {
        // Gauss-Newton on [bone direction; twist_weight * rotation] with numeric derivatives.
        theta = A.colPivHouseholderQr().solve(omega);
        const Vector3d t =
            has_dir[j] ? (parent.transpose() * want).eval() : (local * our_dir[j]).eval();
        auto residual = [&](const Eigen::VectorXd& th) {
          Eigen::VectorXd r(12);
          const Matrix3d R = exp_map(A * th);
          r.head<3>() = R * our_dir[j] - t;
          const Matrix3d D = settings.twist_weight * (R - local);
          for (int c = 0; c < 3; ++c) r.segment<3>(3 + 3 * c) = D.col(c);
          return r;
        };
        for (int it = 0; it < 12; ++it) {
          const Eigen::VectorXd r0 = residual(theta);
          Eigen::MatrixXd J(12, n);
          for (int k = 0; k < n; ++k) {
            Eigen::VectorXd th = theta;
            th(k) += 1e-6;
            J.col(k) = (residual(th) - r0) / 1e-6;
          }
          const Eigen::VectorXd step = (J.transpose() * J + 1e-9 * Eigen::MatrixXd::Identity(n, n))
                                           .ldlt()
                                           .solve(-J.transpose() * r0);
          theta += step;
          if (step.norm() < 1e-10) break;
        }
      }
      bool clamped = false;
      for (int k = 0; k < n; ++k) {
        const DofSpec& d = spec.dofs[k];
        if (!std::isfinite(theta(k))) theta(k) = 0;
        const double c = std::clamp(theta(k), d.lower_rad, d.upper_rad);
        clamped |= c != theta(k);
        pose.dofs[dof_offset[j] + k] = c;
        theta(k) = c;
      }
      G[j] = parent * exp_map(A * theta);
      rep.clamped_frames[j] += clamped;
    }
    // Step 5: within the clip's largest step from the previous frame. The step is 0 at s = 0
    // (the previous pose) and continuous in s, so the bisection keeps a blend that satisfies
    // the limit; a blend of two poses within the DOF bounds is within them.
    if (settings.limit_steps_to_clip && !result.poses.empty()) {
      const Pose& previous = result.poses.back();
      if (max_joint_step_rad(skeleton, previous, pose) > rep.clip_max_step_rad) {
        const std::vector<double> solved = pose.dofs;
        auto blend = [&](double s) {
          for (int k = 0; k < dof_count; ++k)
            pose.dofs[k] = previous.dofs[k] + s * (solved[k] - previous.dofs[k]);
        };
        double lo = 0, hi = 1;
        for (int it = 0; it < 40; ++it) {
          blend(0.5 * (lo + hi));
          (max_joint_step_rad(skeleton, previous, pose) <= rep.clip_max_step_rad ? lo : hi) =
              0.5 * (lo + hi);
        }
        blend(lo);
        ++rep.limited_frames;
      }
    }
    const std::array<Mat3, kJointCount> posed = global_rotations(skeleton, pose);
    for (int j = 0; j < kJointCount; ++j) {
      if (!has_dir[j]) continue;
      const double e = angle_between(to_eigen(posed[j]) * our_dir[j], wanted[j]);
      rep.max_direction_error_rad[j] = std::max(rep.max_direction_error_rad[j], e);
      rep.mean_direction_error_rad[j] += e / frames;
    }
    // Root translation: the clip root's travel, scaled by the leg ratio; height above ground.
    const Vector3d root = W * ev(p.position[0]);
    Vec3 t;
    if (!settings.in_place) {
      t.x = scale * (root.x() - root_start.x());
      t.z = scale * (root.z() - root_start.z());
    }
    t.y = scale * (root.y() - ground) - root_above_ankle;
    for (int k = 0; k < 3; ++k) {
      t[k] = std::clamp(t[k], -skeleton.max_root_translation_m, skeleton.max_root_translation_m);
    }
    pose.root_translation = t;
    result.poses.push_back(std::move(pose));
  }
  return result;
}

}  // namespace scanrig
