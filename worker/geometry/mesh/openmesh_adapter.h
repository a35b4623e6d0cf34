#pragma once
// TriangleMesh <-> OpenMesh TriMesh, for algorithms that want a half-edge structure
// (decimation, local remeshing, one-ring walks).
//
// This header includes OpenMesh (~2 s per translation unit): include it only from .cpp files,
// never from another header. Positions and normals are double precision.
// GCC 12 with -fsanitize reports a false -Wmaybe-uninitialized inside OpenMesh's property
// vectors (VectorT default construction); it is OpenMesh's code, not a use of ours.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#pragma GCC diagnostic pop

#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace scanrig {

struct OpenMeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge | OpenMesh::Attributes::Status);
};
using OpenMeshTriMesh = OpenMesh::TriMesh_ArrayKernelT<OpenMeshTraits>;

struct ToOpenMeshSettings {
  /// OpenMesh's kernel cannot hold non-manifold configurations (an edge with three faces, a
  /// vertex whose fans would make a complex vertex): such faces are refused on insertion.
  /// false: fail with a message naming the first refused face. true: skip them and count.
  bool skip_non_manifold_faces = false;
};

struct ToOpenMeshResult {
  OpenMeshTriMesh mesh;
  /// Input face index of each OpenMesh face (same order, minus skipped ones).
  std::vector<int32_t> source_face;
  int64_t skipped_faces = 0;
};

/// Vertex i of the input is OpenMesh vertex i (all positions are added, used or not); normals
/// are copied when present. Precondition: validate_mesh(mesh) passed.
StatusOr<ToOpenMeshResult> to_openmesh(const TriangleMesh& mesh,
                                       const ToOpenMeshSettings& settings = {});

/// Positions, faces and (if the mesh has the vertex-normal property filled) normals, skipping
/// deleted elements (so this works before garbage_collection()).
TriangleMesh from_openmesh(const OpenMeshTriMesh& mesh, bool copy_normals = true);

}  // namespace scanrig
