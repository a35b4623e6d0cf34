#include "animate/foot_contact.h"

#include <algorithm>
#include <limits>

#include "model/kinematics.h"

namespace scanrig {

Status FootContactSettings::validate() const {
  if (!(min_ankle_weight > 0 && min_ankle_weight <= 1)) {
    return absl::InvalidArgumentError("min_ankle_weight must be in (0, 1]");
  }
  if (std::isinf(floor_y_m)) return absl::InvalidArgumentError("floor_y_m must be finite or NaN");
  return absl::OkStatus();
}

std::array<double, 2> lowest_foot_points(const Skeleton& skeleton, const TriangleMesh& rest,
                                         const std::vector<int>& left,
                                         const std::vector<int>& right, const Pose& pose) {
  const SkeletonState state = forward_kinematics(skeleton, pose);
  std::array<double, 2> lowest{std::numeric_limits<double>::infinity(),
                               std::numeric_limits<double>::infinity()};
  for (int side = 0; side < 2; ++side) {
    for (const int v : side == 0 ? left : right) {
      lowest[side] =
          std::min(lowest[side], skinned_point(skeleton, state, rest.skin[v], rest.positions[v]).y);
    }
  }
  return lowest;
}

StatusOr<FootContactReport> plant_feet(const Skeleton& skeleton, const TriangleMesh& rest,
                                       std::vector<Pose>* poses,
                                       const FootContactSettings& settings) {
  SCANRIG_RETURN_IF_ERROR(settings.validate());
  if (!rest.has_skin() || rest.skin.size() != rest.positions.size()) {
    return absl::FailedPreconditionError("planting the feet needs the skinned rest mesh");
  }
  std::vector<int> feet[2];
  FootContactReport report;
  report.floor_y_m = std::numeric_limits<double>::infinity();
  for (int v = 0; v < rest.vertex_count(); ++v) {
    report.floor_y_m = std::min(report.floor_y_m, rest.positions[v].y);
    for (int k = 0; k < SkinInfluences::kMaxInfluences; ++k) {
      const int bone = rest.skin[v].bone[k];
      if (rest.skin[v].weight[k] < settings.min_ankle_weight) continue;
      if (bone == kLAnkle) feet[0].push_back(v);
      if (bone == kRAnkle) feet[1].push_back(v);
    }
  }
  if (feet[0].empty() || feet[1].empty()) {
    return absl::FailedPreconditionError("the rest mesh has no vertex weighted to an ankle");
  }
  if (!std::isnan(settings.floor_y_m)) report.floor_y_m = settings.floor_y_m;
  report.foot_vertices = {static_cast<int>(feet[0].size()), static_cast<int>(feet[1].size())};
  for (Pose& pose : *poses) {
    const std::array<double, 2> low = lowest_foot_points(skeleton, rest, feet[0], feet[1], pose);
    const double standing = std::min(low[0], low[1]) - report.floor_y_m;
    report.max_float_before_m = std::max(report.max_float_before_m, standing);
    report.max_sink_before_m = std::max(report.max_sink_before_m, -standing);
    report.max_correction_m = std::max(report.max_correction_m, std::abs(standing));
    pose.root_translation.y -= standing;
  }
  return report;
}

}  // namespace scanrig
