#include "mesh/normals.h"

#include "mesh/triangle_geometry.h"

namespace scanrig {

Vec3 face_normal(const TriangleMesh& mesh, int32_t f) {
  const Face& t = mesh.faces[f];
  return normalized(
      triangle_normal_scaled(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]));
}

std::vector<Vec3> compute_face_normals(const TriangleMesh& mesh) {
  std::vector<Vec3> n(mesh.faces.size());
  for (int32_t f = 0; f < mesh.face_count(); ++f) n[f] = face_normal(mesh, f);
  return n;
}

std::vector<Vec3> area_weighted_vertex_normals(const TriangleMesh& mesh) {
  std::vector<Vec3> n(mesh.positions.size());
  for (const Face& t : mesh.faces) {
    // |(b-a) x (c-a)| = 2 * area, so summing the unnormalised cross product weights by area.
    const Vec3 w =
        triangle_normal_scaled(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
    for (int k = 0; k < 3; ++k) n[t[k]] += w;
  }
  for (Vec3& v : n) v = normalized(v);
  return n;
}

void compute_vertex_normals(TriangleMesh& mesh) {
  mesh.normals = area_weighted_vertex_normals(mesh);
}

}  // namespace scanrig
