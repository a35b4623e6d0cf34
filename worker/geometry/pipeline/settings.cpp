#include "pipeline/settings.h"

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <type_traits>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

using nlohmann::json;

// One settings struct's fields by JSON key: a setter that type-checks the value, and a getter
// for settings_to_json. Declaring each field once keeps the two directions from drifting.
class FieldTable {
 public:
  template <typename T>
  FieldTable& number(const char* key, T* field) {
    static_assert(std::is_arithmetic_v<T>);
    fields_[key] = {[field, key](const json& v) -> Status {
                      if constexpr (std::is_same_v<T, bool>) {
                        if (!v.is_boolean()) return type_error(key, "true or false");
                        *field = v.get<bool>();
                      } else if constexpr (std::is_integral_v<T>) {
                        if (!v.is_number_integer()) return type_error(key, "an integer");
                        *field = v.get<T>();
                      } else {
                        if (!v.is_number()) return type_error(key, "a number");
                        *field = v.get<T>();
                      }
                      return absl::OkStatus();
                    },
                    [field] { return json(*field); }};
    return *this;
  }

  FieldTable& custom(const char* key, std::function<Status(const json&)> set,
                     std::function<json()> get) {
    fields_[key] = {std::move(set), std::move(get)};
    return *this;
  }

  Status apply(const std::string& section, const json& object) const {
    if (!object.is_object()) {
      return absl::InvalidArgumentError(
          absl::StrCat("settings section '", section, "' must be a JSON object"));
    }
    for (const auto& [key, value] : object.items()) {
      const auto it = fields_.find(key);
      if (it == fields_.end()) {
        std::string known;
        for (const auto& [name, unused] : fields_) known += (known.empty() ? "" : ", ") + name;
        return absl::InvalidArgumentError(
            absl::StrCat("unknown setting '", section, ".", key, "' (known: ", known, ")"));
      }
      if (Status s = it->second.set(value); !s.ok()) {
        return annotate(s, absl::StrCat("setting '", section, ".", key, "'"));
      }
    }
    return absl::OkStatus();
  }

  json dump() const {
    json out = json::object();
    for (const auto& [key, field] : fields_) out[key] = field.get();
    return out;
  }

 private:
  static Status type_error(const char* key, const char* want) {
    return absl::InvalidArgumentError(absl::StrCat("'", key, "' must be ", want));
  }
  struct Field {
    std::function<Status(const json&)> set;
    std::function<json()> get;
  };
  std::map<std::string, Field> fields_;
};

FieldTable fit_fields(FitSettings& s) {
  FieldTable t;
  t.custom(
      "mode",
      [&s](const json& v) -> Status {
        if (!v.is_string()) return absl::InvalidArgumentError("'mode' must be rpm, icp or cicp");
        SCANRIG_ASSIGN_OR_RETURN(s.mode, parse_fit_mode(v.get<std::string>()));
        return absl::OkStatus();
      },
      [&s] { return json(fit_mode_name(s.mode)); });
  t.number("lambda", &s.lambda)
      .number("k_nearest", &s.k_nearest)
      .number("step_size", &s.step_size)
      .number("annealing_rate", &s.annealing_rate)
      .number("initial_temperature_m2", &s.initial_temperature_m2)
      .number("max_initial_temperature_m2", &s.max_initial_temperature_m2)
      .number("final_temperature_m2", &s.final_temperature_m2)
      .number("convergence_fraction", &s.convergence_fraction)
      .number("slack_distance_factor", &s.slack_distance_factor)
      .number("sinkhorn_iterations", &s.sinkhorn_iterations)
      .number("min_normal_dot", &s.min_normal_dot)
      .number("coarse_to_fine", &s.coarse_to_fine)
      .number("max_iterations_per_temperature", &s.max_iterations_per_temperature)
      .number("max_iterations", &s.max_iterations)
      .number("time_limit_s", &s.time_limit_s)
      .number("threads", &s.threads)
      .number("poor_fit_distance_m", &s.poor_fit_distance_m)
      .number("final_lambda_fraction", &s.final_lambda_fraction)
      .number("tangential_weight", &s.tangential_weight)
      .number("fold_guard", &s.fold_guard)
      .number("min_angle_fraction", &s.min_angle_fraction)
      .number("reference_min_angle_deg", &s.reference_min_angle_deg)
      .number("surface_refine_iterations", &s.surface_refine_iterations);
  return t;
}

FieldTable map_fields(MapSettings& s) {
  FieldTable t;
  t.number("resolution", &s.resolution)
      .number("max_distance_m", &s.max_distance_m)
      .number("fold_tolerance_m", &s.fold_tolerance_m)
      .number("fill_holes", &s.fill_holes)
      .number("threads", &s.threads);
  return t;
}

FieldTable adaptive_fields(PipelineSettings& p) {
  FieldTable t;
  t.number("enabled", &p.adaptive_enabled)
      .number("target_error_m", &p.adaptive.target_error_m)
      .number("max_triangles", &p.adaptive.max_triangles)
      .number("max_depth", &p.adaptive.max_depth);
  return t;
}

FieldTable metric_fields(MetricSettings& s) {
  FieldTable t;
  t.number("samples", &s.samples)
      .number("target_relative_error", &s.target_relative_error)
      .number("confidence_z", &s.confidence_z)
      .number("absolute_error_floor_m", &s.absolute_error_floor_m)
      .number("initial_samples", &s.initial_samples)
      .number("precise", &s.precise)
      .number("samples_per_face", &s.samples_per_face)
      .number("min_samples", &s.min_samples)
      .number("max_samples", &s.max_samples)
      .number("both_directions", &s.both_directions)
      .number("per_vertex_error", &s.per_vertex_error)
      .number("seed", &s.seed)
      .number("threads", &s.threads);
  return t;
}

FieldTable export_fields(ExportSettings& s) {
  FieldTable t;
  t.number("glb", &s.glb)
      .number("pictures", &s.pictures)
      .number("picture_height", &s.picture_height)
      .number("draco_max_level", &s.draco_max_level)
      .number("level_draco", &s.level_draco)
      .number("normal_map_size", &s.normal_map_size)
      .number("displacement_picture_size", &s.displacement_picture_size)
      .number("root_bone", &s.root_bone)
      .number("t_pose", &s.t_pose)
      .number("walk_clip", &s.walk_clip);
  return t;
}

FieldTable vector_displacement_fields(VectorDisplacementSettings& s) {
  FieldTable t;
  t.number("enabled", &s.enabled)
      .number("snap_from_m", &s.snap_from_m)
      .number("max_move_m", &s.max_move_m)
      .number("threads", &s.threads);
  return t;
}

FieldTable residual_fields(ResidualSettings& s) {
  FieldTable t;
  t.number("enabled", &s.enabled).number("max_triangles", &s.max_triangles);
  return t;
}

FieldTable extent_fields(ScanExtentSettings& s) {
  FieldTable t;
  t.number("radius_quantile", &s.radius_quantile)
      .number("far_outlier_factor", &s.far_outlier_factor)
      .number("max_edge_factor", &s.max_edge_factor)
      .number("max_cut_fraction", &s.max_cut_fraction)
      .number("max_extent_m", &s.max_extent_m);
  return t;
}

FieldTable garment_fields(GarmentChoiceSettings& s) {
  FieldTable t;
  t.number("enabled", &s.enabled)
      .number("min_leg_bridge_area_fraction", &s.min_leg_bridge_area_fraction)
      .number("hem_quantile", &s.hem_quantile)
      .number("min_arm_bridge_area_fraction", &s.min_arm_bridge_area_fraction)
      .number("arm_reach_quantile", &s.arm_reach_quantile)
      .number("max_residual_ratio", &s.max_residual_ratio)
      .number("max_fit_distance_ratio", &s.max_fit_distance_ratio)
      .number("straighten_covered_knees", &s.straighten_covered_knees)
      .number("try_wrap", &s.try_wrap)
      .number("wrap_closing_radius_m", &s.wrap_closing_radius_m)
      .number("wrap_voxel_m", &s.wrap_voxel_m)
      .number("wrap_lift_m", &s.wrap_lift_m)
      .number("wrap_vertices", &s.wrap_vertices);
  return t;
}

FieldTable verdict_fields(VerdictSettings& s) {
  FieldTable t;
  t.number("level", &s.level)
      .number("min_coverage_5mm", &s.min_coverage_5mm)
      .number("min_coverage_1mm", &s.min_coverage_1mm)
      .number("max_mean_error_m", &s.max_mean_error_m)
      .number("max_rms_error_m", &s.max_rms_error_m)
      .number("max_unmapped_area_fraction", &s.max_unmapped_area_fraction)
      .number("stop_after_poor_fit", &s.stop_after_poor_fit);
  return t;
}

FieldTable register_fields(RegisterSettings& s) {
  FieldTable t;
  t.number("max_iterations", &s.max_iterations)
      .number("function_tolerance", &s.function_tolerance)
      .number("facial_pose_weight", &s.facial_pose_weight)
      .number("prior_weight", &s.prior_weight)
      .number("length_bound_tolerance", &s.length_bound_tolerance)
      .number("min_landmark_separation_m", &s.min_landmark_separation_m)
      .number("max_joint_rms_mm", &s.max_joint_rms_mm)
      .number("facial_warp", &s.facial_warp)
      .number("warp_anchor_distance_m", &s.warp_anchor_distance_m)
      .number("max_warp_anchors", &s.max_warp_anchors)
      .number("voxel_size_m", &s.voxel_size_m)
      .number("closing_radius_voxels", &s.closing_radius_voxels)
      .number("max_ray_distance_m", &s.max_ray_distance_m)
      .number("max_voxels", &s.max_voxels);
  return t;
}

// All sections of the document, by key.
std::map<std::string, FieldTable> sections(PipelineSettings& p) {
  std::map<std::string, FieldTable> out;
  out.emplace("extent", extent_fields(p.extent));
  out.emplace("register", register_fields(p.registration));
  out.emplace("fit", fit_fields(p.fit));
  out.emplace("map", map_fields(p.map));
  out.emplace("adaptive", adaptive_fields(p));
  out.emplace("metrics", metric_fields(p.metrics));
  out.emplace("export", export_fields(p.export_settings));
  out.emplace("verdict", verdict_fields(p.verdict));
  out.emplace("residual", residual_fields(p.residual));
  out.emplace("vector_displacement", vector_displacement_fields(p.vector_displacement));
  out.emplace("garment", garment_fields(p.garment));
  return out;
}

}  // namespace

Status PipelineSettings::validate() const {
  // Each stage's message names its section already ("fit settings: ...").
  SCANRIG_RETURN_IF_ERROR(extent.validate());
  SCANRIG_RETURN_IF_ERROR(registration.validate());
  SCANRIG_RETURN_IF_ERROR(fit.validate());
  SCANRIG_RETURN_IF_ERROR(map.validate());
  SCANRIG_RETURN_IF_ERROR(adaptive.validate());
  SCANRIG_RETURN_IF_ERROR(metrics.validate());
  SCANRIG_RETURN_IF_ERROR(export_settings.validate());
  SCANRIG_RETURN_IF_ERROR(verdict.validate());
  SCANRIG_RETURN_IF_ERROR(residual.validate());
  SCANRIG_RETURN_IF_ERROR(vector_displacement.validate());
  SCANRIG_RETURN_IF_ERROR(garment.validate());
  if (max_level < 0 || max_level > kMaxUniformLevel) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_level must be in [0, ", kMaxUniformLevel, "], got ", max_level));
  }
  return absl::OkStatus();
}

Status apply_settings_json(std::string_view text, PipelineSettings* settings) {
  if (text.empty()) return settings->validate();
  const json doc = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return absl::InvalidArgumentError("settings are not valid JSON");
  if (!doc.is_object()) return absl::InvalidArgumentError("settings must be a JSON object");
  PipelineSettings updated = *settings;
  const std::map<std::string, FieldTable> tables = sections(updated);
  for (const auto& [key, value] : doc.items()) {
    if (key == "max_level") {
      if (!value.is_number_integer()) {
        return absl::InvalidArgumentError("setting 'max_level' must be an integer");
      }
      updated.max_level = value.get<int>();
      continue;
    }
    const auto it = tables.find(key);
    if (it == tables.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown settings section '", key,
                       "' (known: extent, register, fit, map, vector_displacement, residual, "
                       "garment, adaptive, metrics, export, verdict, max_level)"));
    }
    SCANRIG_RETURN_IF_ERROR(it->second.apply(key, value));
  }
  SCANRIG_RETURN_IF_ERROR(updated.validate());
  *settings = updated;
  return absl::OkStatus();
}

std::string settings_to_json(const PipelineSettings& settings) {
  PipelineSettings copy = settings;
  json out = json::object();
  for (const auto& [key, table] : sections(copy)) out[key] = table.dump();
  out["max_level"] = settings.max_level;
  return out.dump(2);
}

}  // namespace scanrig
