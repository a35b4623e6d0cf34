#include "animate/animate_result.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "animate/animate_detail.h"
#include "animate/export_glb.h"
#include "animate/t_pose.h"
#include "core/file_io.h"
#include "core/stopwatch.h"
#include "io/mesh_file.h"
#include "map/image_io.h"
#include "mesh/measure.h"
#include "mesh/normals.h"
#include "model/kinematics.h"
#include "model/mannequin.h"
#include "model/template.h"
#include "render/render.h"

namespace scanrig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Inverse linear blend skinning: every posed vertex is x = A_i x0 + c_i with A_i, c_i the
// weighted sum of its bones' affine maps (model/skeleton.h), so x0 = A_i^-1 (x - c_i).
StatusOr<std::vector<Vec3>> unpose(const Skeleton& skeleton, const TriangleMesh& skinned_rest,
                                   const std::vector<Vec3>& posed, const Pose& pose) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  std::vector<Vec3> rest(posed.size());
  for (size_t i = 0; i < posed.size(); ++i) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    const SkinInfluences& s = skinned_rest.skin[i];
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      if (s.weight[k] == 0) continue;
      const int b = s.bone[k];
      const Mat3 M = state.joint_world[b].linear * state.stretch[b];
      const Vec3 t = state.joint_world[b].translation - M * skeleton.joints[b].rest_position;
      for (int r = 0; r < 3; ++r) {
        c(r) += s.weight[k] * t[r];
        for (int q = 0; q < 3; ++q) A(r, q) += s.weight[k] * M(r, q);
      }
    }
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(A);
    if (!lu.isInvertible()) {
      return absl::FailedPreconditionError(
          absl::StrCat("vertex ", i, "'s blended bone transform is singular: cannot unpose"));
    }
    const Eigen::Vector3d x0 = lu.solve(Eigen::Vector3d(posed[i].x, posed[i].y, posed[i].z) - c);
    rest[i] = {x0.x(), x0.y(), x0.z()};
  }
  return rest;
}

StatusOr<json> read_json(const fs::path& path) {
  const StatusOr<std::string> text = read_file(path.string());
  if (!text.ok()) return absl::NotFoundError(absl::StrCat("the result has no ", path.string()));
  json j = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), " is not valid JSON"));
  }
  return j;
}

}  // namespace

StatusOr<AnimatableResult> make_animatable_result(const Template& tmpl, const TriangleMesh& fitted,
                                                  const Pose& fitted_pose,
                                                  DisplacementImage displacement,
                                                  const TriangleMesh* layer) {
  if (!tmpl.mesh.has_skin()) {
    return absl::FailedPreconditionError(
        absl::StrCat("template '", tmpl.name, "' has no skin: the result cannot be animated"));
  }
  if (fitted.vertex_count() != tmpl.mesh.vertex_count() || fitted.faces != tmpl.mesh.faces) {
    return absl::FailedPreconditionError(
        absl::StrCat("the fitted mesh (", fitted.vertex_count(),
                     " vertices) does not have the topology of template '", tmpl.name, "' (",
                     tmpl.mesh.vertex_count(), " vertices)"));
  }
  if (static_cast<int>(fitted_pose.dofs.size()) != tmpl.skeleton.dof_count()) {
    return absl::InvalidArgumentError(absl::StrCat("the fitted pose has ", fitted_pose.dofs.size(),
                                                   " DOFs, the template's skeleton ",
                                                   tmpl.skeleton.dof_count()));
  }
  SCANRIG_RETURN_IF_ERROR(check_pose_in_bounds(tmpl.skeleton, fitted_pose));
  SCANRIG_ASSIGN_OR_RETURN(const std::vector<Vec3> rest,
                           unpose(tmpl.skeleton, tmpl.mesh, fitted.positions, fitted_pose));
  AnimatableResult result;
  result.template_name = tmpl.name;
  result.rest_control = tmpl.mesh;  // skin, UV chart and topology of the template
  result.rest_control.positions = rest;
  result.rest_control.normals.clear();
  result.skeleton = tmpl.skeleton;
  result.lengths_m.assign(fitted_pose.lengths_m.begin(), fitted_pose.lengths_m.end());
  const std::vector<Vec3> again = skin_positions(tmpl.skeleton, result.rest_control, fitted_pose);
  for (size_t i = 0; i < again.size(); ++i) {
    result.unpose_residual_m =
        std::max(result.unpose_residual_m, distance(again[i], fitted.positions[i]));
  }
  compute_vertex_normals(result.rest_control);  // the normal volume's normals, at rest
  result.displacement = std::move(displacement);
  if (layer != nullptr && !layer->faces.empty()) {
    if (!layer->has_skin()) {
      return absl::FailedPreconditionError("the residual layer has no skin: it cannot be unposed");
    }
    result.rest_layer = *layer;
    SCANRIG_ASSIGN_OR_RETURN(result.rest_layer.positions,
                             unpose(tmpl.skeleton, *layer, layer->positions, fitted_pose));
    result.rest_layer.normals.clear();
    compute_vertex_normals(result.rest_layer);
  }
  return result;
}

StatusOr<AnimatableResult> load_animatable_result(const std::string& result_dir,
                                                  const std::string& makehuman_dir) {
  const fs::path dir(result_dir);
  if (!fs::is_directory(dir)) {
    return absl::NotFoundError(absl::StrCat("result folder ", result_dir, " does not exist"));
  }
  SCANRIG_ASSIGN_OR_RETURN(const json report, read_json(dir / "report.json"));
  const json* name = nullptr;
  if (report.contains("input") && report["input"].is_object() &&
      report["input"].contains("template") && report["input"]["template"].is_string()) {
    name = &report["input"]["template"];
  }
  if (!name) return absl::InvalidArgumentError("report.json has no input.template");
  if (!report.contains("pose") || !report["pose"].contains("vector") ||
      !report["pose"]["vector"].is_array()) {
    return absl::FailedPreconditionError(
        "report.json has no registered pose: the run stopped before registration");
  }
  const std::string template_name = name->get<std::string>();
  // A run that chose a garment variant (pipeline/garment_choice.h) fitted that variant: the same
  // variant, rebuilt from the garments the report records, is the rest control.
  const json* garment = report.contains("garment") ? &report["garment"] : nullptr;
  const bool variant = garment && garment->is_object() && garment->contains("variant") &&
                       (*garment)["variant"].is_string() && (*garment)["variant"] != "body";
  // The scan's wrap (pipeline/wrap_control.h) cannot be rebuilt without the scan: the run wrote
  // it beside the report, as the template <template>_wrap.
  const bool wrap = variant && (*garment)["variant"] == "wrap";
  MannequinShape shape;
  if (variant && !wrap) {
    if (garment->contains("hem_rest_height_m")) {
      if (!(*garment)["hem_rest_height_m"].is_number()) {
        return absl::InvalidArgumentError("report.json garment.hem_rest_height_m: not a number");
      }
      shape.robe_hem_height_m = (*garment)["hem_rest_height_m"].get<double>();
    }
    if (garment->contains("arm_web_reach")) {
      const json& reach = (*garment)["arm_web_reach"];
      if (!reach.is_array() || reach.size() != 2 || !reach[0].is_number() ||
          !reach[1].is_number()) {
        return absl::InvalidArgumentError(
            "report.json garment.arm_web_reach: not two numbers (left, right)");
      }
      shape.arm_web_reach = {reach[0].get<double>(), reach[1].get<double>()};
    }
    if (shape.plain()) {
      return absl::InvalidArgumentError(absl::StrCat("report.json garment: the variant '",
                                                     (*garment)["variant"].get<std::string>(),
                                                     "' has no hem height and no arm web"));
    }
  }
  SCANRIG_ASSIGN_OR_RETURN(const Template tmpl,
                           wrap      ? read_template(dir.string(), template_name + "_wrap")
                           : variant ? load_garment_variant(template_name, shape)
                                     : load_template(template_name, makehuman_dir));
  std::vector<double> v;
  for (const json& x : report["pose"]["vector"]) {
    if (!x.is_number()) return absl::InvalidArgumentError("report.json pose.vector: not numbers");
    v.push_back(x.get<double>());
  }
  const Pose fitted_pose = Pose::from_vector(tmpl.skeleton, v);
  if (static_cast<int>(v.size()) != fitted_pose.parameter_count()) {
    return absl::InvalidArgumentError(absl::StrCat("report.json pose.vector has ", v.size(),
                                                   " entries, the template's pose ",
                                                   fitted_pose.parameter_count()));
  }
  const fs::path fitted_path = dir / "fitted.obj";
  if (!fs::exists(fitted_path)) {
    return absl::NotFoundError("the result has no fitted.obj: the run stopped before the fit");
  }
  SCANRIG_ASSIGN_OR_RETURN(const TriangleMesh fitted, read_mesh(fitted_path));
  const fs::path image_path = dir / "displacement.png";
  if (!fs::exists(image_path)) {
    return absl::NotFoundError("the result has no displacement.png: the run stopped before map");
  }
  SCANRIG_ASSIGN_OR_RETURN(DisplacementImage displacement,
                           read_displacement_image(image_path.string()));
  StatusOr<AnimatableResult> result =
      make_animatable_result(tmpl, fitted, fitted_pose, std::move(displacement));
  if (!result.ok()) return annotate(result.status(), (dir / "fitted.obj").string());
  return result;
}

Status AnimateFilesSettings::validate() const {
  if (level < 0 || level > 6) return absl::InvalidArgumentError("level must be in [0, 6]");
  if (pictures < 0) return absl::InvalidArgumentError("pictures must be >= 0");
  if (picture_size < 16 || picture_size > 4096) {
    return absl::InvalidArgumentError("picture_size must be in [16, 4096]");
  }
  SCANRIG_RETURN_IF_ERROR(loop_settings.validate());
  return retarget.validate();
}

StatusOr<AnimateFilesReport> animate_to_files(const AnimatableResult& result, const BvhClip& clip,
                                              const std::string& out_dir,
                                              const AnimateFilesSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  const Stopwatch watch;
  RetargetSettings rs = settings.retarget;
  rs.lengths_m = result.lengths_m;
  SCANRIG_ASSIGN_OR_RETURN(RetargetResult motion, retarget(clip, result.skeleton, rs));
  LoopReport loop;
  if (settings.loop) {
    SCANRIG_ASSIGN_OR_RETURN(loop, make_loop(result.skeleton, motion.report.frame_time_s,
                                             &motion.poses, settings.loop_settings));
  }
  FootContactReport feet;
  if (settings.plant_feet) {
    SCANRIG_ASSIGN_OR_RETURN(feet, plant_feet(result.skeleton, result.rest_control, &motion.poses));
  }
  SCANRIG_ASSIGN_OR_RETURN(const DetailAnimator animator,
                           DetailAnimator::create(result.rest_control, result.skeleton,
                                                  result.displacement, settings.level));
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(absl::StrCat("cannot create ", out_dir, ": ", ec.message()));
  }
  AnimateFilesReport report;
  report.retarget = motion.report;
  report.foot_contact = feet;
  report.loop = loop;
  report.frames = static_cast<int>(motion.poses.size());
  report.detail_vertices = animator.rest().mesh.vertex_count();

  // Pictures: the same camera for every frame, framing the whole motion's bounds.
  std::vector<int> picture_frames;
  for (int k = 0; k < settings.pictures && report.frames > 0; ++k) {
    picture_frames.push_back(
        settings.pictures == 1 ? 0 : k * (report.frames - 1) / std::max(1, settings.pictures - 1));
  }
  Bounds all;
  std::vector<AnimatedFrame> pictured;
  for (int f = 0; f < report.frames; ++f) {
    SCANRIG_ASSIGN_OR_RETURN(AnimatedFrame frame, animator.pose(motion.poses[f]));
    char name[32];
    if (settings.write_frame_meshes) {
      std::snprintf(name, sizeof name, "frame_%04d.ply", f);
      SCANRIG_RETURN_IF_ERROR(write_mesh(fs::path(out_dir) / name, frame.detail));
      report.files.push_back(name);
    }
    if (std::find(picture_frames.begin(), picture_frames.end(), f) != picture_frames.end()) {
      const Bounds b = compute_bounds(frame.detail);
      for (int k = 0; k < 3; ++k) {
        all.min[k] = std::min(all.min[k], b.min[k]);
        all.max[k] = std::max(all.max[k], b.max[k]);
      }
      pictured.push_back(std::move(frame));
    }
  }
  RenderSettings rset;
  rset.height = settings.picture_size;
  rset.width = settings.picture_size * 3 / 4;
  const Camera camera =
      frame_bounds(all, normalized(Vec3{-0.5, -0.15, -1}), Camera::Kind::kPerspective,
                   static_cast<double>(rset.width) / rset.height);
  for (size_t k = 0; k < pictured.size(); ++k) {
    SCANRIG_ASSIGN_OR_RETURN(const Image image, render_mesh(pictured[k].detail, camera, rset));
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d.png", picture_frames[k]);
    SCANRIG_RETURN_IF_ERROR(write_png(image, (fs::path(out_dir) / name).string()));
    report.files.push_back(name);
  }
  if (settings.write_glb) {
    GlbAnimation anim{"mocap", motion.report.frame_time_s, motion.poses};
    GlbExportSettings gs;
    gs.root_bone = settings.root_bone;
    const fs::path glb = fs::path(out_dir) / "animated.glb";
    if (settings.t_pose) {
      SCANRIG_ASSIGN_OR_RETURN(const TPoseRest t,
                               t_pose_rest(result.rest_control, result.skeleton));
      gs.rest_rotations = &t.rotation;
      SCANRIG_RETURN_IF_ERROR(
          export_rigged_glb(t.control, t.skeleton, &result.displacement, &anim, glb.string(), gs));
    } else {
      SCANRIG_RETURN_IF_ERROR(export_rigged_glb(result.rest_control, result.skeleton,
                                                &result.displacement, &anim, glb.string(), gs));
    }
    report.files.push_back("animated.glb");
  }
  report.seconds = watch.seconds();
  return report;
}

}  // namespace scanrig
