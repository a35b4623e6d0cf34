#include "pipeline/report_json.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>

#include "fit/fit.h"
#include "io/scan_extent.h"
#include "map/map_scan.h"
#include "map/residual_layer.h"
#include "map/vector_displacement.h"
#include "mesh/regions.h"
#include "metrics/surface_distance.h"
#include "model/skeleton.h"
#include "model/template_cache.h"
#include "pipeline/export.h"
#include "pipeline/verdict.h"
#include "reconstruct/reconstruct.h"
#include "register/register.h"

namespace scanrig {
namespace {

using nlohmann::json;

json vec(Vec3 v) { return json::array({v.x, v.y, v.z}); }

const char* kind_name(LandmarkKind kind) {
  switch (kind) {
    case LandmarkKind::kJoint:
      return "joint";
    case LandmarkKind::kExtremity:
      return "extremity";
    case LandmarkKind::kFacial:
      return "facial";
  }
  return "unknown";
}

json to_json(const FitTemperatureReport& t) {
  return {{"temperature_m2", t.temperature_m2},
          {"iterations", t.iterations},
          {"converged", t.converged},
          {"data_energy_m2", t.data_energy_m2},
          {"shape_energy_m2", t.shape_energy_m2},
          {"entropy_term_m2", t.entropy_term_m2},
          {"largest_step_m", t.largest_step_m},
          {"matched_fraction", t.matched_fraction},
          {"scan_spacing_m", t.scan_spacing_m}};
}

json to_json(const FitDistances& d) {
  return {{"mean_m", d.mean_m}, {"rms_m", d.rms_m}, {"max_m", d.max_m}};
}

json to_json(const DirectionalDistance& d) {
  return {{"samples", d.samples},
          {"area_m2", d.area_m2},
          {"mean_m", d.mean_m},
          {"rms_m", d.rms_m},
          {"max_m", d.max_m},
          {"mean_bound_m", d.mean_bound_m},
          {"rms_bound_m", d.rms_bound_m},
          {"rounds", d.rounds},
          {"within_1mm_fraction", d.within_1mm_fraction},
          {"within_5mm_fraction", d.within_5mm_fraction},
          {"over_holes_fraction", d.over_holes_fraction}};
}

}  // namespace

json to_json(const RegisterReport& r) {
  json landmarks = json::array();
  for (const LandmarkResidual& l : r.landmarks) {
    landmarks.push_back({{"name", l.name},
                         {"kind", kind_name(l.kind)},
                         {"from_ray", l.from_ray},
                         {"target_m", vec(l.target)},
                         {"model_m", vec(l.model)},
                         {"pose_residual_mm", l.pose_residual_mm},
                         {"residual_mm", l.residual_mm}});
  }
  return {{"landmarks", landmarks},
          {"unused_landmarks", r.unused_landmarks},
          {"estimated_joints", r.estimated_joints},
          {"joint_rms_mm", r.joint_rms_mm},
          {"joint_max_mm", r.joint_max_mm},
          {"facial_rms_before_warp_mm", r.facial_rms_before_warp_mm},
          {"facial_max_after_warp_mm", r.facial_max_after_warp_mm},
          {"iterations", r.iterations},
          {"termination", r.termination},
          {"message", r.message},
          {"initial_cost", r.initial_cost},
          {"final_cost", r.final_cost},
          {"at_bounds", r.at_bounds},
          {"warp_anchor_count", r.warp_anchor_count},
          {"voxel_size_m", r.voxel_size_m},
          {"medial_voxel_count", r.medial_voxel_count},
          {"time_rays_ms", r.time_rays_ms},
          {"time_init_ms", r.time_init_ms},
          {"time_solve_ms", r.time_solve_ms},
          {"time_warp_ms", r.time_warp_ms},
          {"time_total_ms", r.time_total_ms}};
}

json to_json(const Pose& pose, const Skeleton& skeleton) {
  json angles = json::object();
  for (int j = 0; j < kJointCount; ++j) {
    const JointSpec& joint = skeleton.joints[j];
    const int offset = skeleton.dof_offset(j);
    for (size_t k = 0; k < joint.dofs.size(); ++k) {
      angles[joint.dofs[k].name] = pose.dofs[offset + k];
    }
  }
  json lengths = json::object();
  for (int g = 0; g < kLengthGroupCount; ++g) {
    lengths[std::string(length_group_name(g))] = pose.lengths_m[g];
  }
  return {{"root_translation_m", vec(pose.root_translation)},
          {"angles_rad", angles},
          {"lengths_m", lengths},
          {"vector", pose.to_vector()}};
}

json to_json(const MeshQuality& q) {
  return {{"min_angle_deg", q.min_angle_deg},
          {"mean_min_angle_deg", q.mean_min_angle_deg},
          {"degenerate_triangles", q.degenerate_triangles},
          {"flipped_triangles", q.flipped_triangles},
          {"reversed_vs_reference", q.reversed_vs_reference},
          {"mean_area_distortion", q.mean_area_distortion},
          {"max_area_distortion", q.max_area_distortion},
          {"has_uvs", q.has_uvs},
          {"uv_stretch", q.uv_stretch},
          {"reference_uv_stretch", q.reference_uv_stretch}};
}

json to_json(const FitReport& r) {
  json temperatures = json::array();
  for (const FitTemperatureReport& t : r.temperatures) temperatures.push_back(to_json(t));
  return {{"mode", fit_mode_name(r.mode)},
          {"termination", fit_termination_name(r.termination)},
          {"message", r.message},
          {"iterations", r.iterations},
          {"initial_temperature_m2", r.initial_temperature_m2},
          {"final_temperature_m2", r.final_temperature_m2},
          {"temperatures", temperatures},
          {"initial_distances", to_json(r.initial_distances)},
          {"final_distances", to_json(r.final_distances)},
          {"matched_fraction", r.matched_fraction},
          {"scan_points", r.scan_points},
          {"scan_spacing_m", r.scan_spacing_m},
          {"scan_levels", r.scan_levels},
          {"faces_with_substitute_frame", r.faces_with_substitute_frame},
          {"faces_without_frame", r.faces_without_frame},
          {"input_quality", to_json(r.input_quality)},
          {"output_quality", to_json(r.output_quality)},
          {"guarded_vertex_steps", r.guarded_vertex_steps},
          {"surface_refine_iterations", r.surface_refine_iterations},
          {"surface_refine_points", r.surface_refine_points},
          {"surface_refine_rms_before_m", r.surface_refine_rms_before_m},
          {"surface_refine_rms_after_m", r.surface_refine_rms_after_m},
          {"surface_refine_seconds", r.surface_refine_seconds},
          {"poor_fit", r.poor_fit},
          {"poor_fit_reason", r.poor_fit_reason},
          {"setup_seconds", r.setup_seconds},
          {"total_seconds", r.total_seconds}};
}

json to_json(const MapReport& r) {
  return {{"scan_vertices", r.scan_vertices},
          {"mapped_vertices", r.mapped_vertices},
          {"unmapped_vertices", r.unmapped_vertices},
          {"folded_vertices", r.folded_vertices},
          {"unmapped_area_fraction", r.unmapped_area_fraction},
          {"folded_area_fraction", r.folded_area_fraction},
          {"scan_triangles", r.scan_triangles},
          {"rasterised_triangles", r.rasterised_triangles},
          {"seam_split_triangles", r.seam_split_triangles},
          {"skipped_triangles", r.skipped_triangles},
          {"chart_texels", r.chart_texels},
          {"covered_chart_texels", r.covered_chart_texels},
          {"covered_fraction", r.covered_fraction},
          {"d_min_m", r.d_min_m},
          {"d_max_m", r.d_max_m},
          {"mean_abs_d_m", r.mean_abs_d_m},
          {"quantisation_scale_m", r.quantisation_scale_m},
          {"quantisation_error_m", r.quantisation_error_m},
          {"seconds_index", r.seconds_index},
          {"seconds_mapping", r.seconds_mapping},
          {"seconds_raster", r.seconds_raster},
          {"seconds_fill", r.seconds_fill},
          {"seconds_total", r.seconds_total}};
}

json to_json(const AdaptiveReport& r) {
  return {{"triangles", r.triangles},     {"vertices", r.vertices},
          {"bisections", r.bisections},   {"max_remaining_error_m", r.max_remaining_error_m},
          {"termination", r.termination}, {"seconds", r.seconds}};
}

json to_json(const MetricReport& r) {
  json regions = json::object();
  for (const RegionDistance& d : r.backward_by_region) {
    json row = to_json(d.backward);
    row["area_fraction"] = d.area_fraction;
    regions[std::string(region_name(d.region))] = row;
  }
  return {{"forward", to_json(r.forward)},
          {"forward_observed", to_json(r.forward_observed)},
          {"backward", to_json(r.backward)},
          {"backward_by_region", regions},
          {"hausdorff_m", r.hausdorff_m},
          {"samples_per_direction", r.samples_per_direction},
          {"threads", r.threads},
          {"build_seconds", r.build_seconds},
          {"query_seconds", r.query_seconds},
          {"query_cpu_seconds", r.query_cpu_seconds},
          {"samples_per_second", r.samples_per_second}};
}

// Which limbs a residual patch spans: surface the control mesh leaves between them.
std::string bridged_limbs(const std::vector<int32_t>& bones) {
  const auto any = [&](std::initializer_list<int> of) {
    for (const int32_t b : bones) {
      if (std::find(of.begin(), of.end(), b) != of.end()) return true;
    }
    return false;
  };
  const bool left_leg = any({kLHip, kLKnee, kLAnkle}), right_leg = any({kRHip, kRKnee, kRAnkle});
  const bool left_arm = any({kLShoulder, kLElbow, kLWrist});
  const bool right_arm = any({kRShoulder, kRElbow, kRWrist});
  const bool torso = any({kRoot, kVl1, kLSternoclavicular, kRSternoclavicular});
  std::string out;
  const auto add = [&](const char* what) { out += (out.empty() ? "" : ", ") + std::string(what); };
  if (left_leg && right_leg) add("both legs");
  if (left_arm && torso) add("left arm and torso");
  if (right_arm && torso) add("right arm and torso");
  return out;
}

json to_json(const VectorDisplacementReport& r) {
  return {{"chart_texels", r.chart_texels},
          {"snapped_texels", r.snapped_texels},
          {"unreached_texels", r.unreached_texels},
          {"mean_move_m", r.mean_move_m},
          {"seconds", r.seconds}};
}

json to_json(const ResidualReport& r) {
  json patches = json::array();
  for (const ResidualPatch& p : r.patches) {
    json bones = json::array();
    for (const int32_t b : p.bones) {
      bones.push_back(b >= 0 && b < kJointCount ? std::string(joint_name(b)) : std::to_string(b));
    }
    patches.push_back({{"triangles", p.triangles},
                       {"area_fraction", p.area_fraction},
                       {"bones", bones},
                       {"bridges", bridged_limbs(p.bones)}});
  }
  return {{"patches", patches},
          {"cut_triangles", r.cut_triangles},
          {"triangles", r.triangles},
          {"vertices", r.vertices},
          {"components", r.components},
          {"area_fraction", r.area_fraction},
          {"cluster_cell_m", r.cluster_cell_m},
          {"seconds", r.seconds}};
}

json to_json(const FitVerdict& v) {
  return {{"poor_fit", v.poor_fit}, {"poor_fit_reason", v.reason}, {"level", v.level}};
}

json to_json(const ExportReport& r) {
  return {{"files", r.files},
          {"glb_bytes", r.glb_bytes},
          {"glb_has_displacement", r.glb_has_displacement},
          {"glb_residual_triangles", r.glb_residual_triangles},
          {"glb_walk_frames", r.glb_walk_frames},
          {"unpose_residual_m", r.unpose_residual_m},
          {"view_width", r.view_width},
          {"view_height", r.view_height},
          {"level_pictures", r.level_pictures},
          {"heat_map_level", r.heat_map_level},
          {"heat_map_max_error_m", r.heat_map_max_error_m},
          {"displacement_picture_range_m", r.displacement_picture_range_m},
          {"triangles_rendered", r.triangles_rendered},
          {"pixels_covered_fitted", r.pixels_covered_fitted},
          {"seconds_unpose", r.seconds_unpose},
          {"levels_glb_bytes", r.levels_glb_bytes},
          {"levels_glb_triangles", r.levels_glb_triangles},
          {"normal_map_mean_tilt_rad", r.normal_map_mean_tilt_rad},
          {"seconds_glb", r.seconds_glb},
          {"seconds_levels_glb", r.seconds_levels_glb},
          {"seconds_render", r.seconds_render},
          {"seconds_png", r.seconds_png},
          {"seconds_total", r.seconds_total}};
}

json to_json(const TemplateCacheReport& r) {
  return {{"outcome", r.outcome},
          {"key", r.key},
          {"path", r.path},
          {"note", r.note},
          {"seconds", r.seconds}};
}

json to_json(const ScanExtentReport& r) {
  return {{"robust_radius_m", r.robust_radius_m},
          {"extent_m", r.extent_m},
          {"far_outlier_vertices", r.far_outlier_vertices},
          {"spurious_triangles", r.spurious_triangles},
          {"removed_triangles", r.removed_triangles},
          {"removed_vertices", r.removed_vertices}};
}

}  // namespace scanrig
