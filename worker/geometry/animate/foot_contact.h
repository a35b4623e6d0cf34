#pragma once
// Feet on the ground for a retargeted clip: retarget() scales the root's height by the leg
// ratio, but the clip's ankles stand at the clip's own height above its floor and our feet are
// not the clip's, so the soles float or sink by centimetres. plant_feet moves the root up or down
// in every frame so that the standing foot -- the lower of the two -- has its lowest vertex
// exactly on the floor; the swinging foot keeps its clearance. Only the root height changes:
// joint angles, and so frame-to-frame joint motion, are untouched.
//
//   SCANRIG_ASSIGN_OR_RETURN(RetargetResult motion, retarget(clip, skeleton));
//   SCANRIG_ASSIGN_OR_RETURN(FootContactReport r, plant_feet(skeleton, rest_mesh, &motion.poses));
#include <array>
#include <cmath>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/skeleton.h"

namespace scanrig {

struct FootContactSettings {
  /// The floor's height (world y, m); NaN: the rest mesh's lowest vertex (the template stands
  /// on its floor at rest).
  double floor_y_m = std::nan("");
  /// A vertex belongs to a foot when its weight on that ankle is at least this.
  double min_ankle_weight = 0.5;

  Status validate() const;
};

struct FootContactReport {
  double floor_y_m = 0;
  std::array<int, 2> foot_vertices{};  ///< left, right
  /// The standing foot's lowest vertex above the floor before the correction, m (negative:
  /// sunk), the largest over the frames each way.
  double max_float_before_m = 0;
  double max_sink_before_m = 0;
  /// Largest |root height change| applied, m.
  double max_correction_m = 0;
};

/// The lowest skinned vertex of each foot (left, right: vertices weighted to kLAnkle / kRAnkle)
/// in `pose`, world y in m.
std::array<double, 2> lowest_foot_points(const Skeleton& skeleton, const TriangleMesh& rest,
                                         const std::vector<int>& left,
                                         const std::vector<int>& right, const Pose& pose);

/// Corrects every pose's root height (see above). `rest` is the skinned rest mesh the poses
/// drive (e.g. the avatar's rest control mesh). Errors: a mesh without skin, no vertex on one
/// of the ankles, invalid settings.
StatusOr<FootContactReport> plant_feet(const Skeleton& skeleton, const TriangleMesh& rest,
                                       std::vector<Pose>* poses,
                                       const FootContactSettings& settings = {});

}  // namespace scanrig
