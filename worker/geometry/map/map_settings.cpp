// MapSettings::validate, ResidualSettings::validate and VectorDisplacementSettings::validate,
// apart from the algorithm so that a front end can check a job's settings without linking the
// stage (the scanrig_settings library).
#include "map/map_scan.h"
#include "map/residual_layer.h"
#include "map/vector_displacement.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace scanrig {

Status MapSettings::validate() const {
  if (resolution < 2 || resolution > 16384) {
    return absl::InvalidArgumentError("map settings: resolution must be in [2, 16384], got " +
                                      std::to_string(resolution));
  }
  if (!(max_distance_m > 0) || !std::isfinite(max_distance_m)) {
    return absl::InvalidArgumentError("map settings: max_distance_m must be > 0");
  }
  if (!(fold_tolerance_m >= 0) || !std::isfinite(fold_tolerance_m)) {
    return absl::InvalidArgumentError("map settings: fold_tolerance_m must be >= 0");
  }
  if (threads < 0) return absl::InvalidArgumentError("map settings: threads must be >= 0");
  return absl::OkStatus();
}

Status ResidualSettings::validate() const {
  if (max_triangles < 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("residual settings: max_triangles must be >= 100, got ", max_triangles));
  }
  return absl::OkStatus();
}

Status VectorDisplacementSettings::validate() const {
  if (!(snap_from_m >= 0) || !std::isfinite(snap_from_m)) {
    return absl::InvalidArgumentError("vector_displacement settings: snap_from_m must be >= 0");
  }
  if (!(max_move_m > 0) || !std::isfinite(max_move_m)) {
    return absl::InvalidArgumentError("vector_displacement settings: max_move_m must be > 0");
  }
  if (threads < 0) {
    return absl::InvalidArgumentError("vector_displacement settings: threads must be >= 0");
  }
  return absl::OkStatus();
}

}  // namespace scanrig
