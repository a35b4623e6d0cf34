#include "io/scan.h"

#include "absl/strings/str_cat.h"

namespace scanrig {

PointCloud Scan::points() const {
  if (!is_mesh()) return cloud;
  PointCloud out;
  out.positions = mesh.positions;
  out.normals = mesh.normals;
  out.colors = mesh.colors;
  return out;
}

Status IoLimits::validate() const {
  if (max_file_bytes <= 0) return absl::InvalidArgumentError("max_file_bytes must be positive");
  if (geometry.max_vertices <= 0 || geometry.max_faces <= 0) {
    return absl::InvalidArgumentError("vertex and face caps must be positive");
  }
  if (geometry.max_vertices > (int64_t{1} << 31) - 1 ||
      geometry.max_faces > (int64_t{1} << 31) - 1) {
    return absl::InvalidArgumentError("vertex and face caps must fit 32-bit indices");
  }
  if (max_polygon_vertices < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_polygon_vertices is ", max_polygon_vertices, ", must be >= 3"));
  }
  if (!(draco_max_elements_per_byte > 0)) {
    return absl::InvalidArgumentError("draco_max_elements_per_byte must be positive");
  }
  return absl::OkStatus();
}

}  // namespace scanrig
