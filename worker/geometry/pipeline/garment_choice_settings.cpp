// GarmentChoiceSettings::validate, apart from the choice so that a front end can check a job's
// settings without linking the stages (the scanrig_settings library).
#include <cmath>

#include "absl/strings/str_cat.h"
#include "pipeline/garment_choice.h"

namespace scanrig {

Status GarmentChoiceSettings::validate() const {
  if (!(min_leg_bridge_area_fraction >= 0 && min_leg_bridge_area_fraction <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("garment settings: min_leg_bridge_area_fraction must be in [0, 1], got ",
                     min_leg_bridge_area_fraction));
  }
  if (!(min_arm_bridge_area_fraction >= 0 && min_arm_bridge_area_fraction <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("garment settings: min_arm_bridge_area_fraction must be in [0, 1], got ",
                     min_arm_bridge_area_fraction));
  }
  if (!(arm_reach_quantile >= 0.5 && arm_reach_quantile <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: arm_reach_quantile must be in [0.5, 1], got ", arm_reach_quantile));
  }
  if (!(hem_quantile >= 0.5 && hem_quantile <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("garment settings: hem_quantile must be in [0.5, 1], got ", hem_quantile));
  }
  if (!(max_residual_ratio > 0 && max_residual_ratio <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: max_residual_ratio must be in (0, 1], got ", max_residual_ratio));
  }
  if (!(max_fit_distance_ratio > 0 && std::isfinite(max_fit_distance_ratio))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: max_fit_distance_ratio must be positive, got ", max_fit_distance_ratio));
  }
  if (!(wrap_voxel_m >= 0.002 && wrap_voxel_m <= 0.05)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: wrap_voxel_m must be in [0.002, 0.05] m, got ", wrap_voxel_m));
  }
  if (!(wrap_closing_radius_m >= 2 * wrap_voxel_m && wrap_closing_radius_m <= 0.3)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: wrap_closing_radius_m must be at least twice wrap_voxel_m and at "
        "most 0.3 m, got ",
        wrap_closing_radius_m));
  }
  if (!(wrap_lift_m >= 0 && wrap_lift_m < wrap_closing_radius_m)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment settings: wrap_lift_m must be in [0, wrap_closing_radius_m), got ", wrap_lift_m));
  }
  if (wrap_vertices < 500 || wrap_vertices > 20000) {
    return absl::InvalidArgumentError(
        absl::StrCat("garment settings: wrap_vertices must be 500 to 20000, got ", wrap_vertices));
  }
  return absl::OkStatus();
}

}  // namespace scanrig
