// AdaptiveSettings::validate, apart from the algorithm so that a front end can check a job's
// settings without linking the stage (the scanrig_settings library).
#include "reconstruct/reconstruct.h"

#include <cmath>

namespace scanrig {

Status AdaptiveSettings::validate() const {
  if (!(target_error_m >= 0) || !std::isfinite(target_error_m)) {
    return absl::InvalidArgumentError("adaptive settings: target_error_m must be >= 0");
  }
  if (max_triangles < 1)
    return absl::InvalidArgumentError("adaptive settings: max_triangles must be >= 1");
  if (max_depth < 0 || max_depth > 40) {
    return absl::InvalidArgumentError("adaptive settings: max_depth must be in [0, 40]");
  }
  return absl::OkStatus();
}

}  // namespace scanrig
