#include "map/control_surface.h"

#include <cmath>
#include <string>

#include "mesh/normals.h"
#include "mesh/validate.h"

namespace scanrig {

StatusOr<std::vector<Vec3>> control_vertex_normals(const TriangleMesh& control) {
  const size_t n = control.positions.size();
  // area_weighted_vertex_normals gives zero for a vertex without usable faces: caught below.
  std::vector<Vec3> normals =
      control.normals.size() == n ? control.normals : area_weighted_vertex_normals(control);
  for (size_t v = 0; v < n; ++v) {
    const double len = norm(normals[v]);
    if (!(len > 1e-20) || !std::isfinite(len)) {
      return absl::InvalidArgumentError("control mesh: vertex " + std::to_string(v) +
                                        " has no usable normal (isolated or degenerate faces)");
    }
    normals[v] = normals[v] / len;
  }
  return normals;
}

Status validate_control_mesh(const TriangleMesh& control) {
  SCANRIG_RETURN_IF_ERROR(annotate(validate_mesh(control), "control mesh"));
  if (control.uv_faces.size() != control.faces.size() || control.uvs.empty()) {
    return absl::FailedPreconditionError(
        "control mesh: needs a UV chart (uvs and one uv_face per face) for the displacement map");
  }
  for (size_t f = 0; f < control.uv_faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t i = control.uv_faces[f][k];
      if (i < 0 || i >= static_cast<int32_t>(control.uvs.size())) {
        return absl::InvalidArgumentError("control mesh: uv_face " + std::to_string(f) +
                                          " has index " + std::to_string(i) + " out of range");
      }
    }
  }
  for (size_t i = 0; i < control.uvs.size(); ++i) {
    if (!std::isfinite(control.uvs[i].x) || !std::isfinite(control.uvs[i].y)) {
      return absl::InvalidArgumentError("control mesh: uv " + std::to_string(i) + " is not finite");
    }
  }
  return absl::OkStatus();
}

void control_point_and_normal(const TriangleMesh& control, const std::vector<Vec3>& normals,
                              int32_t face, double a, double b, Vec3* pc, Vec3* nc) {
  const Face& f = control.faces[face];
  const double c = 1 - a - b;
  *pc = a * control.positions[f[0]] + b * control.positions[f[1]] + c * control.positions[f[2]];
  *nc = a * normals[f[0]] + b * normals[f[1]] + c * normals[f[2]];
}

Vec3 normal_volume_point(const TriangleMesh& control, const std::vector<Vec3>& normals,
                         const NormalVolumeCoordinates& c) {
  Vec3 pc, nc;
  control_point_and_normal(control, normals, c.face, c.a, c.b, &pc, &nc);
  return pc + c.d * nc;
}

Vec2 chart_point(const TriangleMesh& control, int32_t face, double a, double b) {
  const Face& t = control.uv_faces[face];
  return a * control.uvs[t[0]] + b * control.uvs[t[1]] + (1 - a - b) * control.uvs[t[2]];
}

}  // namespace scanrig
