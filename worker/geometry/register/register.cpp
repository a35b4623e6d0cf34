#include "register/register.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include <ceres/ceres.h>
#include <spdlog/spdlog.h>
#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/stopwatch.h"
#include "mesh/normals.h"
#include "model/kinematics.h"
#include "register/face_warp.h"
#include "register/medial_surface.h"

namespace scanrig {
namespace {

Status invalid(const std::string& m) { return absl::InvalidArgumentError(m); }

// One bone-carried point contributing `weight` to a landmark's model position: joints and
// sites have one term, a surface point one per corner and bone influence.
struct Term {
  int bone;
  Vec3 rest;
  double weight;
};

struct Target {
  std::string name;
  LandmarkKind kind;
  Vec3 y;
  double weight;  // of the squared residual
  bool from_ray;
  const LandmarkDefinition* def;
  std::vector<Term> terms;
};

Vec3 rest_position(const Template& t, const LandmarkDefinition& def) {
  switch (def.kind) {
    case LandmarkDefinition::Kind::kJoint:
      return t.skeleton.joints[def.index].rest_position;
    case LandmarkDefinition::Kind::kSite:
      return t.skeleton.sites[def.index].rest_position;
    case LandmarkDefinition::Kind::kSurface: {
      const Face& f = t.mesh.faces[def.face];
      return def.barycentric.x * t.mesh.positions[f[0]] +
             def.barycentric.y * t.mesh.positions[f[1]] +
             def.barycentric.z * t.mesh.positions[f[2]];
    }
  }
  return {};
}

Status check_definition(const Template& t, const LandmarkDefinition& def) {
  const std::string what = absl::StrCat("template landmark ", def.name);
  switch (def.kind) {
    case LandmarkDefinition::Kind::kJoint:
      if (def.index < 0 || def.index >= kJointCount) return invalid(what + " names no joint");
      return absl::OkStatus();
    case LandmarkDefinition::Kind::kSite:
      if (def.index < 0 || def.index >= static_cast<int>(t.skeleton.sites.size())) {
        return invalid(what + " names no site");
      }
      return absl::OkStatus();
    case LandmarkDefinition::Kind::kSurface:
      if (def.face < 0 || def.face >= t.mesh.face_count()) {
        return invalid(what + " names no triangle");
      }
      if (t.mesh.skin.size() != t.mesh.positions.size()) {
        return absl::FailedPreconditionError(what + " is on the surface but the mesh has no skin");
      }
      for (int k = 0; k < 3; ++k) {
        const int v = t.mesh.faces[def.face][k];
        if (v < 0 || v >= t.mesh.vertex_count()) return invalid(what + " has a bad vertex");
      }
      if (!is_finite(def.barycentric)) return invalid(what + " has non-finite barycentrics");
      return absl::OkStatus();
  }
  return invalid(what + " has an unknown kind");
}

std::vector<Term> terms_of(const Template& t, const LandmarkDefinition& def) {
  switch (def.kind) {
    case LandmarkDefinition::Kind::kJoint:
      return {{def.index, t.skeleton.joints[def.index].rest_position, 1.0}};
    case LandmarkDefinition::Kind::kSite:
      return {{t.skeleton.sites[def.index].joint, t.skeleton.sites[def.index].rest_position, 1.0}};
    case LandmarkDefinition::Kind::kSurface: {
      std::vector<Term> terms;
      const Face& f = t.mesh.faces[def.face];
      for (int c = 0; c < 3; ++c) {
        const SkinInfluences& s = t.mesh.skin[f[c]];
        for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
          const double w = def.barycentric[c] * s.weight[k];
          if (w != 0.0 && s.bone[k] >= 0 && s.bone[k] < kJointCount) {
            terms.push_back({s.bone[k], t.mesh.positions[f[c]], w});
          }
        }
      }
      return terms;
    }
  }
  return {};
}

Vec3 model_point(const Skeleton& s, const SkeletonState& st, const std::vector<Term>& terms) {
  Vec3 p;
  for (const Term& t : terms) p += t.weight * bone_point(s, st, t.bone, t.rest);
  return p;
}

// ---- Small rotation helpers -------------------------------------------------------------------

Eigen::Matrix3d to_eigen(const Mat3& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  return e;
}

Mat3 from_eigen(const Eigen::Matrix3d& e) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = e(r, c);
  return m;
}

Eigen::Vector3d ev(Vec3 v) { return {v.x, v.y, v.z}; }
Vec3 vv(const Eigen::Vector3d& e) { return {e(0), e(1), e(2)}; }

// The rotation vector of R (inverse of rotation_exp), with |omega| <= pi.
Vec3 rotation_log(const Mat3& r) {
  const Eigen::AngleAxisd aa(to_eigen(r));
  return vv(aa.angle() * aa.axis());
}

// The smallest rotation taking unit a to unit b.
Mat3 rotation_between(Vec3 a, Vec3 b) {
  const Vec3 c = cross(a, b);
  const double s = norm(c), cs = dot(a, b);
  if (s < 1e-12) {
    if (cs > 0) return Mat3::identity();
    // Opposite: half a turn about any axis perpendicular to a.
    const Vec3 helper = std::abs(a.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    return rotation_exp(M_PI * normalized(cross(a, helper)));
  }
  return rotation_exp(std::atan2(s, cs) * (c / s));
}

// Rotation taking the frame of (u0, l0) onto that of (u, l): u0 -> u exactly, the plane of the
// bend onto the observed one. Straight limbs fall back to the smallest rotation.
Mat3 align_two(Vec3 u0, Vec3 l0, Vec3 u, Vec3 l) {
  const Vec3 a0 = normalized(u0), a = normalized(u);
  const Vec3 n0 = cross(a0, l0), n = cross(a, l);
  if (norm(n0) < 1e-3 * norm(l0) || norm(n) < 1e-3 * norm(l)) return rotation_between(a0, a);
  const Vec3 b0 = normalized(n0), b = normalized(n);
  const Vec3 c0 = cross(a0, b0), c = cross(a, b);
  Mat3 f0, f;
  for (int r = 0; r < 3; ++r) {
    f0(r, 0) = a0[r];
    f0(r, 1) = b0[r];
    f0(r, 2) = c0[r];
    f(r, 0) = a[r];
    f(r, 1) = b[r];
    f(r, 2) = c[r];
  }
  return f * f0.transposed();
}

// Joint angles whose exp map is closest to rotation vector omega, clamped to the bounds.
void set_joint_rotation(const JointSpec& spec, Vec3 omega, double* theta) {
  const int n = static_cast<int>(spec.dofs.size());
  Eigen::MatrixXd a(3, n);
  for (int k = 0; k < n; ++k) a.col(k) = ev(spec.dofs[k].axis);
  const Eigen::VectorXd x = a.colPivHouseholderQr().solve(ev(omega));
  for (int k = 0; k < n; ++k) {
    theta[k] = std::clamp(x(k), spec.dofs[k].lower_rad, spec.dofs[k].upper_rad);
  }
}

double angle_between(Vec3 a, Vec3 b) { return std::atan2(norm(cross(a, b)), dot(a, b)); }

// ---- Ceres cost ------------------------------------------------------------------------------

class LandmarkCost final : public ceres::CostFunction {
 public:
  LandmarkCost(const Skeleton& skeleton, const std::vector<Target>& targets, double prior)
      : skeleton_(skeleton), targets_(targets), prior_(prior) {
    ndof_ = skeleton.dof_count();
    cols_ = 3 + ndof_ + kLengthGroupCount;
    set_num_residuals(3 * static_cast<int>(targets.size()) + (ndof_ - 3) + kLengthGroupCount);
    mutable_parameter_block_sizes()->push_back(cols_);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* x = parameters[0];
    Pose pose;
    pose.root_translation = {x[0], x[1], x[2]};
    pose.dofs.assign(x + 3, x + 3 + ndof_);
    for (int g = 0; g < kLengthGroupCount; ++g) pose.lengths_m[g] = x[3 + ndof_ + g];
    const SkeletonState st = forward_kinematics(skeleton_, pose);
    double* jac = jacobians != nullptr ? jacobians[0] : nullptr;
    if (jac != nullptr) std::fill(jac, jac + num_residuals() * cols_, 0.0);
    int row = 0;
    for (const Target& t : targets_) {
      const double sw = std::sqrt(t.weight);
      const Vec3 r = sw * (model_point(skeleton_, st, t.terms) - t.y);
      residuals[row] = r.x;
      residuals[row + 1] = r.y;
      residuals[row + 2] = r.z;
      if (jac != nullptr) {
        for (const Term& term : t.terms) {
          accumulate_bone_point_jacobian(skeleton_, st, term.bone, term.rest, sw * term.weight,
                                         jac + row * cols_);
        }
      }
      row += 3;
    }
    // The weak rest-pose prior (RegisterSettings::prior_weight); the root stays free.
    for (int k = 3; k < ndof_; ++k, ++row) {
      residuals[row] = prior_ * pose.dofs[k];
      if (jac != nullptr) jac[row * cols_ + 3 + k] = prior_;
    }
    for (int g = 0; g < kLengthGroupCount; ++g, ++row) {
      residuals[row] = prior_ * (pose.lengths_m[g] - skeleton_.length_groups[g].rest_length_m);
      if (jac != nullptr) jac[row * cols_ + 3 + ndof_ + g] = prior_;
    }
    return true;
  }

 private:
  const Skeleton& skeleton_;
  const std::vector<Target>& targets_;
  double prior_;
  int ndof_ = 0;
  int cols_ = 0;
};

// ---- Analytic initialisation -----------------------------------------------------------------

struct LengthPair {
  const char* a;
  const char* b;
  int group;
};

constexpr LengthPair kLengthPairs[] = {
    {"l_shoulder", "l_elbow", kUpperArm},
    {"r_shoulder", "r_elbow", kUpperArm},
    {"l_elbow", "l_wrist", kForearm},
    {"r_elbow", "r_wrist", kForearm},
    {"l_hip", "l_knee", kThigh},
    {"r_hip", "r_knee", kThigh},
    {"l_knee", "l_ankle", kShank},
    {"r_knee", "r_ankle", kShank},
    {"l_wrist", "l_hand_tip", kHand},
    {"r_wrist", "r_hand_tip", kHand},
    {"l_ankle", "l_toe_tip", kFoot},
    {"r_ankle", "r_toe_tip", kFoot},
    {"l_sternoclavicular", "l_shoulder", kClavicle},
    {"r_sternoclavicular", "r_shoulder", kClavicle},
    {"skullbase", "head_top", kHead},
    {"humanoid_root", "vl1", kSpine},
    {"vl1", "skullbase", kSpine},
};

struct Limb {
  int base, middle, end;
};
constexpr Limb kLimbs[] = {{kLShoulder, kLElbow, kLWrist},
                           {kRShoulder, kRElbow, kRWrist},
                           {kLHip, kLKnee, kLAnkle},
                           {kRHip, kRKnee, kRAnkle}};

class InitContext {
 public:
  InitContext(const Template& t, const LandmarkSet& points) : t_(t), points_(points) {
    for (const LandmarkDefinition& d : t.landmarks) defs_[d.name] = &d;
  }
  std::optional<Vec3> target(const std::string& name) const {
    const auto it = points_.points.find(name);
    if (it == points_.points.end()) return std::nullopt;
    return it->second;
  }
  std::optional<Vec3> rest(const std::string& name) const {
    const auto it = defs_.find(name);
    if (it == defs_.end()) return std::nullopt;
    return rest_position(t_, *it->second);
  }
  const LandmarkDefinition* def(const std::string& name) const {
    const auto it = defs_.find(name);
    return it == defs_.end() ? nullptr : it->second;
  }

 private:
  const Template& t_;
  const LandmarkSet& points_;
  std::map<std::string, const LandmarkDefinition*> defs_;
};

// True for a missing elbow or knee whose limb ends and mirror joint are present.
bool hidden_middle_joint_is_recoverable(const std::string& name, const LandmarkSet& points) {
  const auto given = [&](int joint) {
    return points.points.count(std::string(joint_name(joint))) != 0;
  };
  for (size_t i = 0; i < std::size(kLimbs); ++i) {
    const Limb& limb = kLimbs[i];
    if (joint_name(limb.middle) != name) continue;
    const Limb& mirror = kLimbs[i ^ 1];  // kLimbs pairs left and right
    return given(limb.base) && given(limb.end) && given(mirror.base) && given(mirror.middle) &&
           given(mirror.end);
  }
  return false;
}

Status check_degenerate(const InitContext& ctx, const RegisterSettings& settings) {
  auto check = [&](const std::string& a, const std::string& b) -> Status {
    const auto pa = ctx.target(a), pb = ctx.target(b);
    if (!pa || !pb) return absl::OkStatus();
    const double d = distance(*pa, *pb);
    if (d < settings.min_landmark_separation_m) {
      return invalid(absl::StrCat(
          "landmarks ", a, " and ", b, " are ", d * 1000.0, " mm apart (less than ",
          settings.min_landmark_separation_m * 1000.0, " mm): a degenerate configuration"));
    }
    return absl::OkStatus();
  };
  for (const LengthPair& p : kLengthPairs) SCANRIG_RETURN_IF_ERROR(check(p.a, p.b));
  SCANRIG_RETURN_IF_ERROR(check("l_hip", "r_hip"));
  SCANRIG_RETURN_IF_ERROR(check("l_shoulder", "r_shoulder"));
  SCANRIG_RETURN_IF_ERROR(check("l_hip", "l_shoulder"));
  SCANRIG_RETURN_IF_ERROR(check("r_hip", "r_shoulder"));
  return absl::OkStatus();
}

Status init_lengths(const Template& t, const InitContext& ctx, const RegisterSettings& settings,
                    Pose* pose) {
  std::array<double, kLengthGroupCount> sum{}, rest_sum{};
  std::array<std::string, kLengthGroupCount> evidence;
  for (const LengthPair& p : kLengthPairs) {
    const auto ya = ctx.target(p.a), yb = ctx.target(p.b);
    const auto ra = ctx.rest(p.a), rb = ctx.rest(p.b);
    if (!ya || !yb || !ra || !rb) continue;
    sum[p.group] += distance(*ya, *yb);
    rest_sum[p.group] += distance(*ra, *rb);
    if (!evidence[p.group].empty()) evidence[p.group] += ", ";
    evidence[p.group] += absl::StrCat(p.a, "-", p.b);
  }
  // Without vl1/skullbase the spine still shows in the hip-to-shoulder distance.
  if (rest_sum[kSpine] == 0) {
    const auto lh = ctx.target("l_hip"), rh = ctx.target("r_hip");
    const auto ls = ctx.target("l_shoulder"), rs = ctx.target("r_shoulder");
    const auto lh0 = ctx.rest("l_hip"), rh0 = ctx.rest("r_hip");
    const auto ls0 = ctx.rest("l_shoulder"), rs0 = ctx.rest("r_shoulder");
    if (lh && rh && ls && rs && lh0 && rh0 && ls0 && rs0) {
      sum[kSpine] = distance(0.5 * (*lh + *rh), 0.5 * (*ls + *rs));
      rest_sum[kSpine] = distance(0.5 * (*lh0 + *rh0), 0.5 * (*ls0 + *rs0));
      evidence[kSpine] = "hips-shoulders";
    }
  }
  for (int g = 0; g < kLengthGroupCount; ++g) {
    const LengthGroupSpec& spec = t.skeleton.length_groups[g];
    if (rest_sum[g] <= 0) {
      pose->lengths_m[g] = spec.rest_length_m;
      continue;
    }
    const double length = spec.rest_length_m * sum[g] / rest_sum[g];
    const double tol = settings.length_bound_tolerance;
    if (length > spec.upper_m * (1 + tol) || length < spec.lower_m * (1 - tol)) {
      return invalid(absl::StrCat("the ", length_group_name(g).data(), " length from landmarks ",
                                  evidence[g], " is ", length, " m, ",
                                  length > spec.upper_m ? "above its upper" : "below its lower",
                                  " bound ", length > spec.upper_m ? spec.upper_m : spec.lower_m,
                                  " m: the landmarks do not fit the template's proportions"));
    }
    pose->lengths_m[g] = std::clamp(length, spec.lower_m, spec.upper_m);
  }
  return absl::OkStatus();
}

// Trunk as one rigid body: Kabsch between the model's trunk joints (rest rotations, the new
// lengths) and their targets.
void init_trunk(const Template& t, const InitContext& ctx, Pose* pose) {
  static const char* kTrunk[] = {
      "l_hip", "r_hip",     "l_shoulder",         "r_shoulder",        "humanoid_root",
      "vl1",   "skullbase", "l_sternoclavicular", "r_sternoclavicular"};
  const SkeletonState st = forward_kinematics(t.skeleton, *pose);
  std::vector<Eigen::Vector3d> model, obs;
  for (const char* name : kTrunk) {
    const auto y = ctx.target(name);
    const LandmarkDefinition* d = ctx.def(name);
    if (!y || d == nullptr || d->kind != LandmarkDefinition::Kind::kJoint) continue;
    model.push_back(ev(st.joint_world[d->index].translation));
    obs.push_back(ev(*y));
  }
  if (model.size() < 3) return;
  Eigen::Vector3d cm = Eigen::Vector3d::Zero(), co = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < model.size(); ++i) {
    cm += model[i];
    co += obs[i];
  }
  cm /= static_cast<double>(model.size());
  co /= static_cast<double>(model.size());
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < model.size(); ++i) h += (model[i] - cm) * (obs[i] - co).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  // Model points rotate about the root: y = R (m - o) + o + t  =>  t = co - R (cm - o) - o.
  const Eigen::Vector3d o = ev(t.skeleton.joints[kRoot].rest_position);
  pose->root_translation = vv(co - r * (cm - o) - o);
  set_joint_rotation(t.skeleton.joints[kRoot], rotation_log(from_eigen(r)),
                     &pose->dofs[t.skeleton.dof_offset(kRoot)]);
}

// Each limb: the middle joint's 1 DOF from the bend angle, then the base joint's 3 DOFs from
// the directions of the two segments.
void init_limbs(const Template& t, const InitContext& ctx, Pose* pose) {
  const Skeleton& s = t.skeleton;
  for (const Limb& limb : kLimbs) {
    const auto yb = ctx.target(std::string(joint_name(limb.base)));
    const auto ym = ctx.target(std::string(joint_name(limb.middle)));
    const auto ye = ctx.target(std::string(joint_name(limb.end)));
    if (!yb || !ye) continue;
    const SkeletonState st = forward_kinematics(s, *pose);
    const Mat3 gpar = st.joint_world[s.joints[limb.base].parent].linear;
    const JointSpec& base = s.joints[limb.base];
    const JointSpec& mid = s.joints[limb.middle];
    const Vec3 u0 = st.stretch[limb.base] * (mid.rest_position - base.rest_position);
    const Vec3 l0 =
        st.stretch[limb.middle] * (s.joints[limb.end].rest_position - mid.rest_position);
    const DofSpec& hinge = mid.dofs[0];
    if (!ym) {
      // A hidden middle joint (a knee under drapery): the segment lengths are known from the
      // other side, so the base-to-end distance fixes the bend; the swing about the base-end
      // axis is left as in the rest pose, for the solver and its prior to settle.
      const Vec3 reach = gpar.transposed() * (*ye - *yb);
      const double want = norm(reach);
      auto reach_err = [&](double th) {
        return std::abs(norm(u0 + rotation_exp(th * hinge.axis) * l0) - want);
      };
      double best = 0, best_err = reach_err(0);
      constexpr int kSteps = 180;
      for (int i = 0; i <= kSteps; ++i) {
        const double th = hinge.lower_rad + (hinge.upper_rad - hinge.lower_rad) * i / kSteps;
        if (const double e = reach_err(th); e < best_err - 1e-12) {
          best = th;
          best_err = e;
        }
      }
      pose->dofs[s.dof_offset(limb.middle)] = best;
      const Mat3 r = rotation_between(u0 + rotation_exp(best * hinge.axis) * l0, reach);
      set_joint_rotation(base, rotation_log(r), &pose->dofs[s.dof_offset(limb.base)]);
      continue;
    }
    const Vec3 u = gpar.transposed() * (*ym - *yb);
    const Vec3 l = gpar.transposed() * (*ye - *ym);
    // 1-DOF middle joint: match the angle between the segments (grid, then golden section).
    const double want = angle_between(u, l);
    auto err = [&](double th) {
      return std::abs(angle_between(u0, rotation_exp(th * hinge.axis) * l0) - want);
    };
    double best = 0, best_err = err(0);
    constexpr int kSteps = 90;
    for (int i = 0; i <= kSteps; ++i) {
      const double th = hinge.lower_rad + (hinge.upper_rad - hinge.lower_rad) * i / kSteps;
      const double e = err(th);
      if (e < best_err - 1e-12) {
        best = th;
        best_err = e;
      }
    }
    double lo = std::max(hinge.lower_rad, best - (hinge.upper_rad - hinge.lower_rad) / kSteps);
    double hi = std::min(hinge.upper_rad, best + (hinge.upper_rad - hinge.lower_rad) / kSteps);
    for (int it = 0; it < 40; ++it) {
      const double m1 = lo + 0.382 * (hi - lo), m2 = lo + 0.618 * (hi - lo);
      if (err(m1) < err(m2)) {
        hi = m2;
      } else {
        lo = m1;
      }
    }
    const double theta_mid = 0.5 * (lo + hi);
    pose->dofs[s.dof_offset(limb.middle)] = theta_mid;
    // Base joint: rotate the rest configuration onto the observed one.
    const Mat3 r = align_two(u0, rotation_exp(theta_mid * hinge.axis) * l0, u, l);
    set_joint_rotation(base, rotation_log(r), &pose->dofs[s.dof_offset(limb.base)]);
  }
}

std::string dof_display_name(const Skeleton& s, int k) {
  int offset = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const int n = static_cast<int>(s.joints[j].dofs.size());
    if (k < offset + n) {
      const std::string& name = s.joints[j].dofs[k - offset].name;
      return name.empty() ? absl::StrCat(joint_name(j).data(), ".dof", k - offset) : name;
    }
    offset += n;
  }
  return "?";
}

Vec3 surface_point(const TriangleMesh& mesh, const LandmarkDefinition& def) {
  const Face& f = mesh.faces[def.face];
  return def.barycentric.x * mesh.positions[f[0]] + def.barycentric.y * mesh.positions[f[1]] +
         def.barycentric.z * mesh.positions[f[2]];
}

// Eq. 5 on the posed mesh. The warp moves vertex i by h_i f(x_i), h_i its skin weight on the
// head bone, so nothing below the neck moves at all; zero-offset anchors on the head away from
// the face keep the back of the head and the neck where the skeleton put them. A landmark is a
// barycentric combination of vertices rather than a vertex, so interpolating f at the landmark
// alone leaves a small second-order miss; the data values are corrected by the miss and the
// (near-identity, linear) map re-solved until the landmarks match to 0.01 um.
void apply_face_warp(const std::vector<Target>& targets, const RegisterSettings& settings,
                     TriangleMesh* mesh, RegisterReport* report) {
  const int nv = mesh->vertex_count();
  std::vector<double> head(nv, 0.0);
  for (int i = 0; i < nv; ++i) {
    const SkinInfluences& s = mesh->skin[i];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (s.bone[k] == kSkullbase) head[i] += s.weight[k];
    }
  }
  std::vector<const Target*> facial;
  std::vector<std::string> skipped;
  for (const Target& t : targets) {
    if (t.kind != LandmarkKind::kFacial) continue;
    bool movable = t.def->kind == LandmarkDefinition::Kind::kSurface;
    if (movable) {
      for (int c = 0; c < 3; ++c) movable = movable && head[mesh->faces[t.def->face][c]] >= 0.5;
    }
    if (movable) {
      facial.push_back(&t);
    } else {
      skipped.push_back(t.name);
    }
  }
  if (!skipped.empty()) {
    report->warp_note =
        absl::StrCat("not warped (not on the head's surface): ", absl::StrJoin(skipped, ", "));
  }
  if (facial.empty()) return;
  const std::vector<Vec3> rest = mesh->positions;
  std::vector<Vec3> centres;
  for (const Target* t : facial) centres.push_back(surface_point(*mesh, *t->def));

  // Anchors: head vertices away from every facial landmark, spread by farthest-point sampling.
  std::vector<int> candidates;
  std::vector<double> dist(nv, 0.0);
  for (int i = 0; i < nv; ++i) {
    if (head[i] < 0.5) continue;
    double d = 1e300;
    for (const Vec3& c : centres) d = std::min(d, distance(rest[i], c));
    if (d > settings.warp_anchor_distance_m) {
      candidates.push_back(i);
      dist[i] = d;
    }
  }
  const size_t k_face = centres.size();
  while (static_cast<int>(centres.size() - k_face) < settings.max_warp_anchors &&
         !candidates.empty()) {
    int best = -1;
    double best_d = -1;
    for (int i : candidates) {
      if (dist[i] > best_d) {
        best_d = dist[i];
        best = i;
      }
    }
    if (best < 0 || best_d <= 0) break;
    centres.push_back(rest[best]);
    for (int i : candidates) dist[i] = std::min(dist[i], distance(rest[i], rest[best]));
  }
  report->warp_anchor_count = static_cast<int>(centres.size() - k_face);

  // The landmarks after the warp are linear in the data values V at the facial centres:
  // n_k = c_k + sum_j M_kj V_j with M_kj = sum over corners of b_kc h_c L_j(x_c), L_j the warp's
  // cardinal function of centre j. Solving M V = y - c makes them match exactly.
  const int kf = static_cast<int>(k_face);
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(kf, kf);
  for (int j = 0; j < kf; ++j) {
    std::vector<Vec3> unit(centres.size());
    unit[j] = {1, 0, 0};
    const auto cardinal = fit_rbf_warp(centres, unit);
    if (!cardinal.ok()) {
      report->warp_note =
          absl::StrCat("facial warp skipped: ", std::string(cardinal.status().message()));
      return;
    }
    for (int k = 0; k < kf; ++k) {
      const LandmarkDefinition& d = *facial[k]->def;
      for (int c = 0; c < 3; ++c) {
        const int v = mesh->faces[d.face][c];
        m(k, j) += d.barycentric[c] * head[v] * (*cardinal)(rest[v]).x;
      }
    }
  }
  Eigen::MatrixXd rhs(kf, 3);
  for (int k = 0; k < kf; ++k) {
    const Vec3 miss = facial[k]->y - centres[k];
    rhs.row(k) << miss.x, miss.y, miss.z;
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
  std::vector<Vec3> values(centres.size());
  if (lu.rank() == kf) {
    const Eigen::MatrixXd v = lu.solve(rhs);
    for (int k = 0; k < kf; ++k) values[k] = {v(k, 0), v(k, 1), v(k, 2)};
  } else {
    // Two landmarks the mesh cannot separate (one triangle): interpolate at the centres.
    report->warp_note = "facial landmarks share triangles; the warp matches them approximately";
    for (int k = 0; k < kf; ++k) values[k] = facial[k]->y - centres[k];
  }
  // Rounding leaves ~1e-12 m; a few fixed-point corrections take care of what is left.
  for (int iteration = 0; iteration < 5; ++iteration) {
    const auto warp = fit_rbf_warp(centres, values);
    if (!warp.ok()) {
      report->warp_note =
          absl::StrCat("facial warp skipped: ", std::string(warp.status().message()));
      mesh->positions = rest;
      return;
    }
    for (int i = 0; i < nv; ++i) {
      mesh->positions[i] = head[i] > 0 ? rest[i] + head[i] * (*warp)(rest[i]) : rest[i];
    }
    double worst = 0;
    for (int k = 0; k < kf; ++k) {
      const Vec3 miss = facial[k]->y - surface_point(*mesh, *facial[k]->def);
      worst = std::max(worst, norm(miss));
      values[k] += miss;
    }
    if (worst < 1e-9) break;
  }
  compute_vertex_normals(*mesh);
}

}  // namespace

Vec3 landmark_model_position(const Template& tmpl, const LandmarkDefinition& def,
                             const Pose& pose) {
  const SkeletonState st = forward_kinematics(tmpl.skeleton, pose);
  return model_point(tmpl.skeleton, st, terms_of(tmpl, def));
}

StatusOr<Pose> initial_pose(const Template& tmpl, const LandmarkSet& points,
                            const RegisterSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(validate_skeleton(tmpl.skeleton));
  const InitContext ctx(tmpl, points);
  SCANRIG_RETURN_IF_ERROR(check_degenerate(ctx, settings));
  Pose pose = Pose::rest(tmpl.skeleton);
  SCANRIG_RETURN_IF_ERROR(init_lengths(tmpl, ctx, settings, &pose));
  init_trunk(tmpl, ctx, &pose);
  init_limbs(tmpl, ctx, &pose);
  // Translation within its bound so the solver starts feasible.
  for (int i = 0; i < 3; ++i) {
    const double b = tmpl.skeleton.max_root_translation_m;
    if (std::abs(pose.root_translation[i]) > b) {
      return invalid(absl::StrCat("the landmarks are ", std::abs(pose.root_translation[i]),
                                  " m from the template's origin, beyond the root translation "
                                  "bound ",
                                  b, " m"));
    }
  }
  return pose;
}

StatusOr<RegisterResult> register_to_landmarks(const Template& tmpl, const LandmarkSet& landmarks,
                                               const RegisterScan& scan,
                                               const RegisterSettings& settings,
                                               const StageControl& control) {
  const Stopwatch t_start;
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  SCANRIG_RETURN_IF_ERROR(annotate(validate_skeleton(tmpl.skeleton), "template skeleton"));
  if (tmpl.mesh.vertex_count() == 0) {
    return absl::FailedPreconditionError("template " + tmpl.name + " has no mesh");
  }
  if (tmpl.mesh.skin.size() != tmpl.mesh.positions.size()) {
    return absl::FailedPreconditionError("template " + tmpl.name + " mesh has no skin weights");
  }
  RegisterResult result;
  RegisterReport& report = result.report;

  // Every landmark must be a known, finite name, given once.
  for (const auto& [name, p] : landmarks.points) {
    if (!find_landmark(name)) return invalid("unknown landmark \"" + name + "\"");
    if (!is_finite(p)) return invalid("landmark " + name + " has a non-finite coordinate");
    if (landmarks.rays.count(name) != 0) {
      return invalid("landmark " + name + " is given both as a point and as a ray");
    }
  }
  for (const auto& [name, r] : landmarks.rays) {
    if (!find_landmark(name)) return invalid("unknown landmark \"" + name + "\"");
    if (!is_finite(r.origin) || !is_finite(r.direction) || !(norm(r.direction) > 1e-12)) {
      return invalid("ray landmark " + name + " has a non-finite origin or a zero direction");
    }
  }

  // Section 3.2: rays become points on the discrete medial surface.
  LandmarkSet points;
  points.points = landmarks.points;
  if (!landmarks.rays.empty()) {
    const Stopwatch t0;
    if (scan.mesh == nullptr && scan.points == nullptr) {
      return absl::FailedPreconditionError(
          absl::StrCat("ray landmark ", landmarks.rays.begin()->first,
                       " needs the scan to resolve against, and no scan was given"));
    }
    MedialSurfaceSettings ms;
    ms.voxel_size_m = settings.voxel_size_m;
    ms.closing_radius_voxels = settings.closing_radius_voxels;
    ms.max_voxels = settings.max_voxels;
    SCANRIG_ASSIGN_OR_RETURN(const MedialSurface medial,
                             compute_medial_surface(scan.mesh, scan.points, ms));
    report.voxel_size_m = medial.voxel_size_m;
    report.medial_voxel_count = static_cast<int>(medial.voxel_centres.size());
    for (const auto& [name, ray] : landmarks.rays) {
      SCANRIG_ASSIGN_OR_RETURN(const RayHit hit, closest_point_on_ray(medial, ray));
      if (hit.distance_m > settings.max_ray_distance_m) {
        return invalid(absl::StrCat("ray landmark ", name, " passes ", hit.distance_m * 1000.0,
                                    " mm from the scan's medial surface (more than ",
                                    settings.max_ray_distance_m * 1000.0,
                                    " mm): it does not point at the body"));
      }
      points.points[name] = hit.point;
    }
    report.time_rays_ms = 1e3 * t0.seconds();
  }
  if (control.cancelled()) return absl::CancelledError("registration cancelled");

  // Required landmarks. An elbow or knee hidden under clothing (statues: drapery) may be
  // left out when its limb's ends and its mirror joint are given: the mirror fixes the
  // symmetric segment lengths, and the ends then fix the bend (init_limbs).
  std::vector<std::string> missing;
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    const std::string name(info.name);
    if (!info.required || points.points.count(name) != 0) continue;
    if (hidden_middle_joint_is_recoverable(name, points)) {
      report.estimated_joints.push_back(name);
      continue;
    }
    missing.emplace_back(info.name);
  }
  if (!missing.empty()) {
    return invalid(absl::StrCat("missing required landmark", missing.size() > 1 ? "s" : "", ": ",
                                absl::StrJoin(missing, ", ")));
  }

  // Targets: the landmarks the template defines; the others drop out.
  std::map<std::string, const LandmarkDefinition*> defs;
  for (const LandmarkDefinition& d : tmpl.landmarks) {
    SCANRIG_RETURN_IF_ERROR(check_definition(tmpl, d));
    defs[d.name] = &d;
  }
  std::vector<Target> targets;
  for (const auto& [name, y] : points.points) {
    const auto it = defs.find(name);
    if (it == defs.end()) {
      report.unused_landmarks.push_back(name);
      continue;
    }
    const LandmarkInfo info = *find_landmark(name);
    Target t;
    t.name = name;
    t.kind = info.kind;
    t.y = y;
    t.weight = info.kind == LandmarkKind::kFacial ? settings.facial_pose_weight : 1.0;
    t.from_ray = landmarks.rays.count(name) != 0;
    t.def = it->second;
    t.terms = terms_of(tmpl, *it->second);
    targets.push_back(std::move(t));
  }
  for (const LandmarkInfo& info : landmark_vocabulary()) {
    if (info.required && defs.count(std::string(info.name)) == 0) {
      return absl::FailedPreconditionError(absl::StrCat(
          "template ", tmpl.name, " does not define the required landmark ", info.name.data()));
    }
  }

  // Section 3.3: analytic start, then bound-constrained least squares.
  const Stopwatch t_init;
  SCANRIG_ASSIGN_OR_RETURN(Pose pose, initial_pose(tmpl, points, settings));
  report.time_init_ms = 1e3 * t_init.seconds();
  control.report("register", 0.2, "analytic initialisation done");

  const Stopwatch t_solve;
  std::vector<double> x = pose.to_vector();
  std::vector<double> lower, upper;
  parameter_bounds(tmpl.skeleton, &lower, &upper);
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::clamp(x[i], lower[i], upper[i]);
  {
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    problem.AddResidualBlock(new LandmarkCost(tmpl.skeleton, targets, settings.prior_weight),
                             nullptr, x.data());
    for (size_t i = 0; i < x.size(); ++i) {
      problem.SetParameterLowerBound(x.data(), static_cast<int>(i), lower[i]);
      problem.SetParameterUpperBound(x.data(), static_cast<int>(i), upper[i]);
    }
    ceres::Solver::Options options;
    options.minimizer_type = ceres::TRUST_REGION;
    options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = settings.max_iterations;
    options.function_tolerance = settings.function_tolerance;
    options.gradient_tolerance = 1e-16;
    options.parameter_tolerance = 1e-12;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost)) {
      return absl::InternalError("registration solver failed: " + summary.message);
    }
    report.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    report.termination = ceres::TerminationTypeToString(summary.termination_type);
    report.message = summary.message;
    report.initial_cost = summary.initial_cost;
    report.final_cost = summary.final_cost;
  }
  pose = Pose::from_vector(tmpl.skeleton, x);
  report.time_solve_ms = 1e3 * t_solve.seconds();
  for (size_t i = 0; i < x.size(); ++i) {
    const bool at_lo = x[i] <= lower[i] + 1e-9, at_hi = x[i] >= upper[i] - 1e-9;
    if (!at_lo && !at_hi) continue;
    const int ndof = tmpl.skeleton.dof_count();
    std::string name;
    if (i < 3) {
      name = std::string("root_translation.") + "xyz"[i];
    } else if (static_cast<int>(i) < 3 + ndof) {
      name = dof_display_name(tmpl.skeleton, static_cast<int>(i) - 3);
    } else {
      name = absl::StrCat(length_group_name(static_cast<int>(i) - 3 - ndof).data(), " length");
    }
    report.at_bounds.push_back(absl::StrCat(name, " at ", at_lo ? "lower" : "upper", " bound ",
                                            at_lo ? lower[i] : upper[i]));
  }
  control.report("register", 0.7, "skeleton fitted");

  // Posed mesh and residuals of the skeleton fit.
  result.mesh = pose_mesh(tmpl.skeleton, tmpl.mesh, pose);
  const SkeletonState st = forward_kinematics(tmpl.skeleton, pose);
  double joint_sq = 0, facial_sq = 0;
  int joint_n = 0, facial_n = 0;
  std::string worst;
  double worst_mm = -1;
  for (const Target& t : targets) {
    LandmarkResidual r;
    r.name = t.name;
    r.kind = t.kind;
    r.from_ray = t.from_ray;
    r.target = t.y;
    r.model = model_point(tmpl.skeleton, st, t.terms);
    r.pose_residual_mm = r.residual_mm = distance(r.model, r.target) * 1000.0;
    if (t.kind == LandmarkKind::kFacial) {
      facial_sq += r.pose_residual_mm * r.pose_residual_mm;
      ++facial_n;
    } else {
      joint_sq += r.pose_residual_mm * r.pose_residual_mm;
      ++joint_n;
      report.joint_max_mm = std::max(report.joint_max_mm, r.pose_residual_mm);
      if (r.pose_residual_mm > worst_mm) {
        worst_mm = r.pose_residual_mm;
        worst = t.name;
      }
    }
    report.landmarks.push_back(r);
  }
  report.joint_rms_mm = joint_n > 0 ? std::sqrt(joint_sq / joint_n) : 0.0;
  report.facial_rms_before_warp_mm = facial_n > 0 ? std::sqrt(facial_sq / facial_n) : 0.0;
  if (report.joint_rms_mm > settings.max_joint_rms_mm) {
    return invalid(absl::StrCat("the landmarks do not fit the skeleton: joint residual RMS ",
                                report.joint_rms_mm, " mm exceeds ", settings.max_joint_rms_mm,
                                " mm (worst: ", worst, " ", worst_mm,
                                " mm); check for swapped sides or a landmark on the wrong joint"));
  }

  // Eq. 5: the facial warp, confined to the head.
  if (settings.facial_warp && facial_n > 0) {
    const Stopwatch t_warp;
    apply_face_warp(targets, settings, &result.mesh, &report);
    report.time_warp_ms = 1e3 * t_warp.seconds();
  }
  double facial_max = 0;
  for (size_t i = 0; i < targets.size(); ++i) {
    const Target& t = targets[i];
    if (t.kind != LandmarkKind::kFacial) continue;
    LandmarkResidual& r = report.landmarks[i];
    if (t.def->kind == LandmarkDefinition::Kind::kSurface) {
      r.model = surface_point(result.mesh, *t.def);
      r.residual_mm = distance(r.model, t.y) * 1000.0;
    }
    facial_max = std::max(facial_max, r.residual_mm);
  }
  report.facial_max_after_warp_mm = facial_max;
  result.pose = pose;
  report.time_total_ms = 1e3 * t_start.seconds();
  control.report("register", 1.0, "done");
  spdlog::debug("register: {} landmarks, joint RMS {:.3f} mm, {} iterations ({}), {:.1f} ms",
                targets.size(), report.joint_rms_mm, report.iterations, report.termination,
                report.time_total_ms);
  return result;
}

}  // namespace scanrig
