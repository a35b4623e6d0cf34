#pragma once
// Registration of the control model to a scan's landmarks (paper section 3; docs/pipeline.md,
// "register").
//
//   SCANRIG_ASSIGN_OR_RETURN(auto landmarks, read_landmarks_file(path));
//   SCANRIG_ASSIGN_OR_RETURN(RegisterResult r,
//                            register_to_landmarks(tmpl, landmarks, {.mesh = &scan}, {}));
//   // r.mesh: the posed, re-proportioned control mesh; r.pose; r.report -> report.json
//
// Steps: ray landmarks are resolved against the scan's discrete medial surface (section 3.2);
// the pose is initialised analytically (trunk from shoulders and hips as one rigid body, each
// limb's base and middle joint from its three joints; section 3.3); the joint angles, the 9
// lengths and the root translation are refined by bound-constrained least squares (Eq. 4, Ceres
// with analytic Jacobians; left and right share one length parameter, so they are equal by
// construction); finally the facial shape is matched by a thin-plate RBF warp (Eq. 5) that is
// confined to the head.
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/landmarks.h"
#include "model/skeleton.h"
#include "model/template.h"

namespace scanrig {

struct RegisterSettings {
  /// Ceres iterations of the bound-constrained least squares. The analytic start leaves a
  /// handful of millimetres; 10-30 iterations reach the noise floor.
  int max_iterations = 100;
  /// Relative cost decrease at which the solver stops (Ceres function_tolerance). Smaller costs
  /// iterations for sub-micrometre changes.
  double function_tolerance = 1e-12;
  /// Weight of facial landmarks in the pose objective relative to joints and extremities (1).
  /// They fix the head's twist, which the joints alone cannot, but the subject's face differs
  /// from the template's by up to a centimetre or two, and at weight 1 that difference would
  /// pull the head joints off their landmarks; at 0.02 the joints win everywhere they have a say
  /// (a 12 mm face difference moves them by ~0.1 mm) and the warp takes up the rest.
  double facial_pose_weight = 0.02;
  /// A weak pull (m of residual per rad) of every joint angle towards the rest pose and of
  /// every length towards its rest length (m per m). It only decides what the landmarks leave
  /// free (an arm's twist when the elbow is straight); 1e-3 costs one micro-radian of bias.
  double prior_weight = 1e-3;
  /// Initial lengths more than this fraction beyond a length bound are an error (the landmarks
  /// do not fit a human of the template's proportions); within it they are clamped.
  double length_bound_tolerance = 0.10;
  /// Two landmarks that must be apart (the ends of a segment, left and right hip or shoulder)
  /// closer than this are a degenerate configuration.
  double min_landmark_separation_m = 0.01;
  /// After the fit, a joint-landmark RMS above this is an error rather than a pose: the
  /// landmarks contradict the skeleton (sides swapped, a landmark on the wrong joint).
  double max_joint_rms_mm = 40.0;
  /// Apply the facial RBF warp (Eq. 5) when facial landmarks are present.
  bool facial_warp = true;
  /// Head vertices farther than this from every facial landmark become zero-offset anchors
  /// of the warp (up to `max_warp_anchors`, spread by farthest-point sampling), so the back
  /// of the head and the neck stay where the skeleton put them.
  double warp_anchor_distance_m = 0.06;
  int max_warp_anchors = 32;
  /// Discrete medial surface for ray landmarks (section 3.2): voxel size (the paper's 1 cm),
  /// morphological closing radius in voxels (seals scanner holes up to about twice this), and
  /// how far a ray may pass from the medial surface before it is an error.
  double voxel_size_m = 0.01;
  int closing_radius_voxels = 3;
  double max_ray_distance_m = 0.05;
  /// Cap on the voxel grid; a larger scan gets coarser voxels (recorded in the report).
  int64_t max_voxels = 16'000'000;

  Status validate() const;
};

/// The scan, needed only to resolve ray landmarks. Either may be null.
struct RegisterScan {
  const TriangleMesh* mesh = nullptr;  ///< a closed (or nearly closed) surface
  const PointCloud* points = nullptr;  ///< used when there is no mesh
};

struct LandmarkResidual {
  std::string name;
  LandmarkKind kind = LandmarkKind::kJoint;
  bool from_ray = false;        ///< the target was resolved from a ray
  Vec3 target;                  ///< m, on the scan
  Vec3 model;                   ///< m, on the registered model (after the warp)
  double pose_residual_mm = 0;  ///< |target - model| after the skeleton fit, before the warp
  double residual_mm = 0;       ///< |target - model| of the result
};

struct RegisterReport {
  std::vector<LandmarkResidual> landmarks;
  /// Landmarks in the file that the template does not define (they drop out, as the issue asks).
  std::vector<std::string> unused_landmarks;
  /// Required elbows/knees that were not given (hidden under clothing) and were estimated from
  /// their limb's ends and the mirror side's lengths.
  std::vector<std::string> estimated_joints;
  double joint_rms_mm = 0;  ///< joints and extremities, after the fit
  double joint_max_mm = 0;
  double facial_rms_before_warp_mm = 0;
  double facial_max_after_warp_mm = 0;
  int iterations = 0;
  std::string termination;  ///< Ceres' termination type: CONVERGENCE, NO_CONVERGENCE, ...
  std::string message;      ///< Ceres' message
  double initial_cost = 0;  ///< of the analytic start, 0.5 * sum of squared residuals (m^2)
  double final_cost = 0;
  /// Parameters that ended on a bound ("l_elbow.flexion at upper bound 2.618 rad").
  std::vector<std::string> at_bounds;
  int warp_anchor_count = 0;
  std::string warp_note;    ///< why (part of) the warp was skipped, if it was
  double voxel_size_m = 0;  ///< used for rays; 0 when there were none
  int medial_voxel_count = 0;
  double time_rays_ms = 0, time_init_ms = 0, time_solve_ms = 0, time_warp_ms = 0;
  double time_total_ms = 0;
};

struct RegisterResult {
  TriangleMesh mesh;  ///< posed, re-proportioned and face-warped control mesh (normals fresh)
  Pose pose;
  RegisterReport report;
};

/// Paper section 3: poses and re-proportions the template to the landmarks. Errors
/// (InvalidArgument unless noted) name the landmark or bound: a missing required landmark,
/// non-finite values, a degenerate configuration, lengths beyond the bounds, a ray far from the
/// medial surface (or a ray without a scan: FailedPrecondition), an inconsistent set whose fit
/// leaves joint residuals above `max_joint_rms_mm`.
StatusOr<RegisterResult> register_to_landmarks(const Template& tmpl, const LandmarkSet& landmarks,
                                               const RegisterScan& scan = {},
                                               const RegisterSettings& settings = {},
                                               const StageControl& control = {});

/// The analytic initialisation alone (exposed for tests and the report): lengths from the
/// landmark distances, trunk rigid, limbs from base/middle/end joints. `points` are targets of
/// joints and extremities by landmark name.
StatusOr<Pose> initial_pose(const Template& tmpl, const LandmarkSet& points,
                            const RegisterSettings& settings = {});

/// Model position of landmark `def` for `pose` (joint centre, site, or skinned surface point).
Vec3 landmark_model_position(const Template& tmpl, const LandmarkDefinition& def, const Pose& pose);

}  // namespace scanrig
