// ScanExtentSettings::validate, apart from the cut so that a front end can check a job's
// settings without linking the readers (the scanrig_settings library).
#include "absl/strings/str_cat.h"
#include "io/scan_extent.h"

namespace scanrig {

Status ScanExtentSettings::validate() const {
  auto in = [](double v, double lo, double hi, const char* name) -> Status {
    if (!(v >= lo && v <= hi)) {
      return absl::InvalidArgumentError(
          absl::StrCat("extent setting ", name, " = ", v, " is not in [", lo, ", ", hi, "]"));
    }
    return absl::OkStatus();
  };
  SCANRIG_RETURN_IF_ERROR(in(radius_quantile, 0.5, 1.0, "radius_quantile"));
  SCANRIG_RETURN_IF_ERROR(in(far_outlier_factor, 1.0, 1e6, "far_outlier_factor"));
  SCANRIG_RETURN_IF_ERROR(in(max_edge_factor, 1e-3, 1e6, "max_edge_factor"));
  SCANRIG_RETURN_IF_ERROR(in(max_cut_fraction, 0.0, 1.0, "max_cut_fraction"));
  return in(max_extent_m, 0.01, 1e4, "max_extent_m");
}

}  // namespace scanrig
