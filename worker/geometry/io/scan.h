#pragma once
// What a reader returns, and the caps every reader enforces on untrusted bytes.
#include <cstdint>
#include <string>

#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "mesh/validate.h"

namespace scanrig {

/// A scan as it arrives: a triangle mesh, or points only (a PLY without faces, a Draco point
/// cloud). Exactly one of `mesh` / `cloud` is filled, as `kind` says.
struct Scan {
  enum class Kind { kMesh, kPointCloud };
  Kind kind = Kind::kMesh;
  TriangleMesh mesh;
  PointCloud cloud;

  bool is_mesh() const { return kind == Kind::kMesh; }
  int64_t vertex_count() const {
    return is_mesh() ? mesh.vertex_count() : static_cast<int64_t>(cloud.positions.size());
  }
  /// The points either way (for a mesh its vertices, normals and colours).
  PointCloud points() const;
};

/// Caps on untrusted input, checked BEFORE anything is allocated from a count in a header.
struct IoLimits {
  /// Largest file or byte buffer accepted. 1 GiB holds a 20-million-triangle binary PLY.
  int64_t max_file_bytes = int64_t{1} << 30;
  /// Vertex/face caps and the coordinate bound, shared with validate_mesh.
  GeometryLimits geometry;
  /// Largest polygon (vertex count) accepted in PLY/OBJ faces; bigger ones are fan-triangulated.
  int32_t max_polygon_vertices = 1024;
  /// Draco only: largest number of faces (or points) claimed per compressed byte. Draco's
  /// edgebreaker spends well over 0.1 bit per triangle in practice (measured ~1-2 bytes per
  /// triangle at 14-bit positions), so 64 per byte (1/8 bit each) rejects only files whose
  /// header counts are absurd for their size -- the cheap way to make the decoder allocate.
  double draco_max_elements_per_byte = 64.0;

  Status validate() const;
};

}  // namespace scanrig
