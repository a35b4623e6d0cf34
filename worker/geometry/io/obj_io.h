#pragma once
// Wavefront OBJ reading and writing (positions, UVs, normals, triangles and polygons).
//
// Reading: v (x y z, optional w ignored, optional r g b vertex colours in [0, 1]), vt (u v),
// vn, and f with v, v/vt, v//vn or v/vt/vn corners, 1-based or negative (relative) indices;
// polygons are fan-triangulated. Groups, objects, materials and smoothing groups are ignored.
// UVs stay seam-aware: mesh.uvs holds the vt list and mesh.uv_faces the per-corner UV indices,
// so a 3D vertex may have several UVs. Normals are per corner in OBJ but per vertex here: a
// vertex gets the normalised mean of the normals its corners name. If only some faces have
// texture coordinates (or normals), the UVs (normals) are dropped with a warning, because a
// partial UV layout cannot be represented. Faces that repeat a vertex are dropped (counted).
#include <string>
#include <string_view>

#include "core/status.h"
#include "io/scan.h"

namespace scanrig {

/// Parses OBJ bytes; counts are checked against `limits` as they grow (OBJ has no header).
StatusOr<TriangleMesh> read_obj(std::string_view bytes, const IoLimits& limits = {});

struct ObjWriteSettings {
  /// Digits: false writes the shortest text that reads back as the same float32 (scans);
  /// true the shortest that reads back as the same double (exact round trip).
  bool double_precision = false;
};

/// Writes v (and vt, vn when present) and f with the matching corner forms. Normals are
/// written one per vertex and indexed like the vertices.
StatusOr<std::string> write_obj(const TriangleMesh& mesh, const ObjWriteSettings& settings = {});

}  // namespace scanrig
