// ExportSettings::validate, apart from the algorithm so that a front end can check a job's settings
// without linking the stage (the scanrig_settings library).
#include "pipeline/export.h"

#include "absl/strings/str_cat.h"

namespace scanrig {

Status ExportSettings::validate() const {
  if (picture_height < 32 || picture_height > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("export picture_height must be in [32, 4096], got ", picture_height));
  }
  if (normal_map_size != 0 && (normal_map_size < 16 || normal_map_size > 8192)) {
    return absl::InvalidArgumentError(
        absl::StrCat("export normal_map_size must be 0 or in [16, 8192], got ", normal_map_size));
  }
  if (draco_max_level < 0 || draco_max_level > 5) {
    return absl::InvalidArgumentError(
        absl::StrCat("export draco_max_level must be in [0, 5], got ", draco_max_level));
  }
  if (displacement_picture_size < 32 || displacement_picture_size > 8192) {
    return absl::InvalidArgumentError(absl::StrCat(
        "export displacement_picture_size must be in [32, 8192], got ", displacement_picture_size));
  }
  return absl::OkStatus();
}

}  // namespace scanrig
