// VerdictSettings::validate, apart from the verdict so that a front end can check a job's
// settings without linking the stages (the scanrig_settings library).
#include <cmath>

#include "absl/strings/str_cat.h"
#include "pipeline/verdict.h"

namespace scanrig {
namespace {

Status check_fraction(const char* name, double v) {
  if (!(v >= 0 && v <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("verdict settings: ", name, " must be in [0, 1], got ", v));
  }
  return absl::OkStatus();
}

Status check_distance(const char* name, double v) {
  if (!(v >= 0) || !std::isfinite(v)) {
    return absl::InvalidArgumentError(
        absl::StrCat("verdict settings: ", name, " must be >= 0 m (0: not checked), got ", v));
  }
  return absl::OkStatus();
}

}  // namespace

Status VerdictSettings::validate() const {
  if (level < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("verdict settings: level must be >= 0, got ", level));
  }
  SCANRIG_RETURN_IF_ERROR(check_fraction("min_coverage_5mm", min_coverage_5mm));
  SCANRIG_RETURN_IF_ERROR(check_fraction("min_coverage_1mm", min_coverage_1mm));
  SCANRIG_RETURN_IF_ERROR(check_fraction("max_unmapped_area_fraction", max_unmapped_area_fraction));
  SCANRIG_RETURN_IF_ERROR(check_distance("max_mean_error_m", max_mean_error_m));
  SCANRIG_RETURN_IF_ERROR(check_distance("max_rms_error_m", max_rms_error_m));
  return absl::OkStatus();
}

}  // namespace scanrig
