#include <nlohmann/json.hpp>

#include "register/register.h"

namespace scanrig {
namespace {

const char* kind_name(LandmarkKind k) {
  switch (k) {
    case LandmarkKind::kJoint:
      return "joint";
    case LandmarkKind::kExtremity:
      return "extremity";
    case LandmarkKind::kFacial:
      return "facial";
  }
  return "unknown";
}

nlohmann::json vec(Vec3 v) { return nlohmann::json::array({v.x, v.y, v.z}); }

}  // namespace

std::string register_report_to_json(const RegisterResult& result, const Skeleton& skeleton) {
  using nlohmann::json;
  const RegisterReport& r = result.report;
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
  json dofs = json::object();
  int k = 0;
  for (int j = 0; j < kJointCount; ++j) {
    for (size_t d = 0; d < skeleton.joints[j].dofs.size(); ++d, ++k) {
      const std::string& name = skeleton.joints[j].dofs[d].name;
      const std::string key =
          name.empty() ? std::string(joint_name(j)) + ".dof" + std::to_string(d) : name;
      dofs[key] = k < static_cast<int>(result.pose.dofs.size()) ? result.pose.dofs[k] : 0.0;
    }
  }
  json lengths = json::object();
  for (int g = 0; g < kLengthGroupCount; ++g) {
    lengths[std::string(length_group_name(g))] = result.pose.lengths_m[g];
  }
  const json doc = {
      {"landmarks", landmarks},
      {"unused_landmarks", r.unused_landmarks},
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
      {"warp_note", r.warp_note},
      {"voxel_size_m", r.voxel_size_m},
      {"medial_voxel_count", r.medial_voxel_count},
      {"time_ms",
       {{"rays", r.time_rays_ms},
        {"init", r.time_init_ms},
        {"solve", r.time_solve_ms},
        {"warp", r.time_warp_ms},
        {"total", r.time_total_ms}}},
      {"pose",
       {{"root_translation_m", vec(result.pose.root_translation)},
        {"dofs_rad", dofs},
        {"lengths_m", lengths}}},
  };
  return doc.dump(2) + "\n";
}

}  // namespace scanrig
