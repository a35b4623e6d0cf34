#pragma once
// The control mesh as a continuous surface with interpolated normals (paper section 5,
// Eq. 19-21; docs/pipeline.md, "map"):
//   pc(a, b) = a v_r + b v_s + (1 - a - b) v_t        (r, s, t = corners 0, 1, 2 of the face)
//   nc(a, b) = a n_r + b n_s + (1 - a - b) n_t        (not renormalised: Eq. 20 as written)
//   u(a, b)  = a u_r + b u_s + (1 - a - b) u_t        (the face's corners in the UV chart)
// and a scan point is p = pc(a, b) + d nc(a, b). Mapping (map/) and reconstruction
// (reconstruct/) both go through these functions so they are exact inverses of each other.
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

/// A point of the normal volume: face of the control mesh, barycentrics (a, b) of corners 0
/// and 1 (corner 2 has 1 - a - b) and the displacement d along nc, metres.
struct NormalVolumeCoordinates {
  int32_t face = -1;  ///< -1: not mapped
  double a = 0, b = 0, d = 0;
  bool valid() const { return face >= 0; }
};

/// The per-vertex normals the normal volume is built from: control.normals if it has one unit
/// normal per vertex, else area-weighted vertex normals. Fails on a mesh with a vertex that has
/// no usable normal (isolated or only degenerate faces).
StatusOr<std::vector<Vec3>> control_vertex_normals(const TriangleMesh& control);

/// Checks what mapping and reconstruction need from a control mesh: valid structure, a UV
/// chart (uvs + uv_faces, one per face) with finite coordinates.
Status validate_control_mesh(const TriangleMesh& control);

/// pc(a, b) + d nc(a, b) (Eq. 19).
Vec3 normal_volume_point(const TriangleMesh& control, const std::vector<Vec3>& normals,
                         const NormalVolumeCoordinates& c);

/// pc(a, b) and nc(a, b) (Eq. 20).
void control_point_and_normal(const TriangleMesh& control, const std::vector<Vec3>& normals,
                              int32_t face, double a, double b, Vec3* pc, Vec3* nc);

/// The chart position u(a, b) of Eq. 21.
Vec2 chart_point(const TriangleMesh& control, int32_t face, double a, double b);

}  // namespace scanrig
