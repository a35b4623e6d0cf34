// MetricSettings::validate, apart from the algorithm so that a front end can check a job's settings
// without linking the stage (the scanrig_settings library).
#include "metrics/surface_distance.h"

#include <cmath>

namespace scanrig {

Status MetricSettings::validate() const {
  if (samples < 0) return absl::InvalidArgumentError("metric settings: samples must be >= 0");
  if (!(samples_per_face > 0) || !std::isfinite(samples_per_face)) {
    return absl::InvalidArgumentError("metric settings: samples_per_face must be > 0");
  }
  if (min_samples < 1 || max_samples < min_samples) {
    return absl::InvalidArgumentError("metric settings: need 1 <= min_samples <= max_samples");
  }
  if (threads < 0) return absl::InvalidArgumentError("metric settings: threads must be >= 0");
  if (!(target_relative_error > 0) || !(target_relative_error < 1)) {
    return absl::InvalidArgumentError("metric settings: target_relative_error must be in (0, 1)");
  }
  if (!(confidence_z > 0) || !std::isfinite(confidence_z)) {
    return absl::InvalidArgumentError("metric settings: confidence_z must be > 0");
  }
  if (!(absolute_error_floor_m >= 0)) {
    return absl::InvalidArgumentError("metric settings: absolute_error_floor_m must be >= 0");
  }
  if (initial_samples < 2) {
    return absl::InvalidArgumentError("metric settings: initial_samples must be >= 2");
  }
  return absl::OkStatus();
}

}  // namespace scanrig
