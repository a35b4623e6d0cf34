#include "mesh/openmesh_adapter.h"

#include "absl/strings/str_cat.h"

namespace scanrig {
namespace {

// OpenMesh reports refused faces on its global error stream; the caller gets a Status instead.
class QuietOpenMeshErrors {
 public:
  QuietOpenMeshErrors() : was_enabled_(::omerr().is_enabled()) { ::omerr().disable(); }
  ~QuietOpenMeshErrors() {
    if (was_enabled_) ::omerr().enable();
  }
  QuietOpenMeshErrors(const QuietOpenMeshErrors&) = delete;
  QuietOpenMeshErrors& operator=(const QuietOpenMeshErrors&) = delete;

 private:
  bool was_enabled_;
};

}  // namespace

StatusOr<ToOpenMeshResult> to_openmesh(const TriangleMesh& mesh,
                                       const ToOpenMeshSettings& settings) {
  ToOpenMeshResult out;
  OpenMeshTriMesh& om = out.mesh;
  om.reserve(mesh.positions.size(), mesh.faces.size() * 3 / 2, mesh.faces.size());
  for (const Vec3& p : mesh.positions) om.add_vertex(OpenMeshTriMesh::Point(p.x, p.y, p.z));
  if (mesh.has_normals()) {
    for (size_t i = 0; i < mesh.normals.size(); ++i) {
      const Vec3& n = mesh.normals[i];
      om.set_normal(OpenMesh::VertexHandle(static_cast<int>(i)),
                    OpenMeshTriMesh::Normal(n.x, n.y, n.z));
    }
  }
  QuietOpenMeshErrors quiet;
  out.source_face.reserve(mesh.faces.size());
  for (int32_t f = 0; f < mesh.face_count(); ++f) {
    const Face& t = mesh.faces[f];
    const OpenMesh::FaceHandle fh = om.add_face(
        OpenMesh::VertexHandle(t[0]), OpenMesh::VertexHandle(t[1]), OpenMesh::VertexHandle(t[2]));
    if (!fh.is_valid()) {
      if (!settings.skip_non_manifold_faces) {
        return absl::InvalidArgumentError(absl::StrCat(
            "triangle ", f, " (", t[0], ", ", t[1], ", ", t[2],
            ") would make the mesh non-manifold (complex edge or vertex, or flipped neighbour); "
            "OpenMesh cannot represent it"));
      }
      ++out.skipped_faces;
      continue;
    }
    out.source_face.push_back(f);
  }
  return out;
}

TriangleMesh from_openmesh(const OpenMeshTriMesh& om, bool copy_normals) {
  TriangleMesh out;
  std::vector<int32_t> index(om.n_vertices(), -1);
  const bool normals = copy_normals && om.has_vertex_normals();
  for (const auto vh : om.vertices()) {
    if (om.has_vertex_status() && om.status(vh).deleted()) continue;
    index[vh.idx()] = out.vertex_count();
    const auto& p = om.point(vh);
    out.positions.push_back({p[0], p[1], p[2]});
    if (normals) {
      const auto& n = om.normal(vh);
      out.normals.push_back({n[0], n[1], n[2]});
    }
  }
  for (const auto fh : om.faces()) {
    if (om.has_face_status() && om.status(fh).deleted()) continue;
    Face t{};
    int k = 0;
    for (const auto vh : om.fv_range(fh)) {
      if (k < 3) t[k] = index[vh.idx()];
      ++k;
    }
    if (k == 3) out.faces.push_back(t);
  }
  return out;
}

}  // namespace scanrig
