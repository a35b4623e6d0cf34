#include "mesh/validate.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

Status check_positions(const std::vector<Vec3>& positions, const char* what,
                       const GeometryLimits& limits) {
  for (size_t i = 0; i < positions.size(); ++i) {
    const Vec3 p = positions[i];
    if (!is_finite(p)) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, " ", i, " has a non-finite coordinate (NaN or infinity)"));
    }
    const double m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    if (m > limits.max_abs_coordinate_m) {
      return absl::InvalidArgumentError(absl::StrCat(what, " ", i, " has coordinate ", m,
                                                     " m, beyond the limit of ",
                                                     limits.max_abs_coordinate_m, " m"));
    }
  }
  return absl::OkStatus();
}

template <typename T>
Status check_per_vertex(const std::vector<T>& values, size_t n, const char* what) {
  if (!values.empty() && values.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " has ", values.size(), " entries for ", n, " vertices"));
  }
  return absl::OkStatus();
}

}  // namespace

Status validate_mesh(const TriangleMesh& mesh, const GeometryLimits& limits) {
  const size_t n = mesh.positions.size();
  if (n == 0) return absl::InvalidArgumentError("mesh has no vertices");
  if (mesh.faces.empty()) return absl::InvalidArgumentError("mesh has no triangles");
  if (static_cast<int64_t>(n) > limits.max_vertices) {
    return absl::ResourceExhaustedError(
        absl::StrCat("mesh has ", n, " vertices, more than the limit of ", limits.max_vertices));
  }
  if (static_cast<int64_t>(mesh.faces.size()) > limits.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "mesh has ", mesh.faces.size(), " triangles, more than the limit of ", limits.max_faces));
  }
  SCANRIG_RETURN_IF_ERROR(check_positions(mesh.positions, "vertex", limits));
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || static_cast<size_t>(t[k]) >= n) {
        return absl::InvalidArgumentError(absl::StrCat("triangle ", f, " refers to vertex ", t[k],
                                                       " but the mesh has ", n, " vertices"));
      }
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      return absl::InvalidArgumentError(
          absl::StrCat("triangle ", f, " repeats a vertex (", t[0], ", ", t[1], ", ", t[2], ")"));
    }
  }
  SCANRIG_RETURN_IF_ERROR(check_per_vertex(mesh.normals, n, "normal array"));
  SCANRIG_RETURN_IF_ERROR(check_per_vertex(mesh.skin, n, "skin-weight array"));
  SCANRIG_RETURN_IF_ERROR(check_per_vertex(mesh.colors, n, "colour array"));
  for (const auto& [name, values] : mesh.scalars) {
    SCANRIG_RETURN_IF_ERROR(check_per_vertex(values, n, ("scalar '" + name + "'").c_str()));
  }
  for (size_t i = 0; i < mesh.normals.size(); ++i) {
    if (!is_finite(mesh.normals[i])) {
      return absl::InvalidArgumentError(absl::StrCat("normal ", i, " is not finite"));
    }
  }
  if (!mesh.uv_faces.empty()) {
    if (mesh.uv_faces.size() != mesh.faces.size()) {
      return absl::InvalidArgumentError(absl::StrCat("mesh has ", mesh.uv_faces.size(),
                                                     " UV triangles for ", mesh.faces.size(),
                                                     " triangles"));
    }
    for (size_t f = 0; f < mesh.uv_faces.size(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int32_t i = mesh.uv_faces[f][k];
        if (i < 0 || static_cast<size_t>(i) >= mesh.uvs.size()) {
          return absl::InvalidArgumentError(absl::StrCat("UV triangle ", f, " refers to UV ", i,
                                                         " but there are ", mesh.uvs.size()));
        }
      }
    }
    for (size_t i = 0; i < mesh.uvs.size(); ++i) {
      if (!std::isfinite(mesh.uvs[i].x) || !std::isfinite(mesh.uvs[i].y)) {
        return absl::InvalidArgumentError(absl::StrCat("UV ", i, " is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

Status validate_point_cloud(const PointCloud& cloud, const GeometryLimits& limits) {
  if (cloud.positions.empty()) return absl::InvalidArgumentError("point cloud has no points");
  if (cloud.size() > limits.max_vertices) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "point cloud has ", cloud.size(), " points, more than the limit of ", limits.max_vertices));
  }
  SCANRIG_RETURN_IF_ERROR(check_positions(cloud.positions, "point", limits));
  SCANRIG_RETURN_IF_ERROR(check_per_vertex(cloud.normals, cloud.positions.size(), "normal array"));
  SCANRIG_RETURN_IF_ERROR(check_per_vertex(cloud.colors, cloud.positions.size(), "colour array"));
  for (size_t i = 0; i < cloud.normals.size(); ++i) {
    if (!is_finite(cloud.normals[i])) {
      return absl::InvalidArgumentError(absl::StrCat("normal ", i, " is not finite"));
    }
  }
  return absl::OkStatus();
}

}  // namespace scanrig
