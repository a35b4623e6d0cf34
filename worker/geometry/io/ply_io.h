#pragma once
// PLY (Stanford polygon format) reading and writing, written here rather than taken from a
// library so that every count and index in untrusted bytes is checked before it is used.
//
// Reading: ASCII, binary little- and big-endian. Vertex properties x y z (required, any numeric
// type), nx ny nz, red green blue [alpha] (uchar, or float in [0, 1]); every other float/double
// vertex property lands in mesh.scalars under its own name. Faces: a list property named
// vertex_indices or vertex_index, of any integer types; polygons are fan-triangulated. Other
// elements and properties are skipped. A file without faces (or with zero) is a point cloud.
// Faces that repeat a vertex index are dropped (a zero-area triangle carries no surface) and
// counted in the log; everything else that is wrong is an error naming the element and value.
#include <string>
#include <string_view>

#include "core/status.h"
#include "io/scan.h"

namespace scanrig {

struct PlyWriteSettings {
  /// true: binary little-endian (compact, fast); false: ASCII (diffable, 3-4x larger).
  bool binary = true;
  /// true: positions, normals and scalars as float64 (exact round trip of doubles);
  /// false: float32, the usual choice for scans (~0.1 um at 1 m) and what most tools read.
  bool double_precision = false;
};

/// Parses PLY bytes. Every count in the header is checked against `limits` and against the
/// number of bytes present before anything is allocated.
StatusOr<Scan> read_ply(std::string_view bytes, const IoLimits& limits = {});

/// Writes positions, faces, and whichever of normals, colours (RGBA) and named scalars the mesh
/// has. Scalar names must be PLY tokens (letters, digits, '_', '-', '.').
StatusOr<std::string> write_ply(const TriangleMesh& mesh, const PlyWriteSettings& settings = {});
StatusOr<std::string> write_ply(const PointCloud& cloud, const PlyWriteSettings& settings = {});

}  // namespace scanrig
