#pragma once
// Draco (.drc) meshes and point clouds: the wire format for scans (docs/pipeline.md, "decode").
//
// Hostile input: Draco's decoder sizes its tables from counts in the stream before it checks
// them against the bytes present (edgebreaker: CornerTable::Reset(num_faces, ...); older
// metadata decoders: a buffer of the claimed entry size, and unbounded recursion on nested
// metadata). So decode_draco first runs inspect_draco, which parses the header, walks (and
// bounds) the metadata itself, and reads the counts that precede the connectivity, then
// rejects counts beyond the caps or absurd for the compressed size, all before Draco runs.
//
// What the format gives before decoding (bitstream versions 1.x-2.2 for meshes, 2.3 for
// point clouds):
//   * mesh, sequential:  faces and points, exactly;
//   * mesh, edgebreaker: faces exactly, and the number of encoded *position* vertices (plus the
//     split-symbol count that the decoder also allocates for). The number of decoded *points*
//     (Draco splits a vertex wherever another attribute has a seam) is NOT knowable without
//     decoding the attribute connectivity; it is at most 3 x faces, and it is checked after
//     decoding;
//   * point cloud (sequential or kd-tree): the number of points, exactly.
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"
#include "io/scan.h"

namespace scanrig {

struct DracoEncodeSettings {
  /// Position quantisation, bits per coordinate over the bounding box (1-30; 0 = none,
  /// lossless float32 but ~4x larger). 14 bits on a 2 m scan is 0.12 mm, below scanner noise.
  int position_quantization_bits = 14;
  /// Normal quantisation (octahedral), bits (1-30, 0 = none). 10 bits is ~0.1 degree.
  int normal_quantization_bits = 10;
  /// UV quantisation, bits (1-30, 0 = none). 12 bits is 1/4096 of the chart: one texel of a
  /// 4k displacement map.
  int uv_quantization_bits = 12;
  /// 0 (fastest, largest) to 10 (slowest, smallest); Draco's speed is 10 - level.
  int compression_level = 7;

  Status validate() const;
};

/// Encodes a mesh with edgebreaker: positions, and normals, UVs (seam-aware: one Draco point per
/// distinct (vertex, UV) pair) and colours when present. Skin and scalars are not encoded.
StatusOr<std::string> encode_draco(const TriangleMesh& mesh,
                                   const DracoEncodeSettings& settings = {});
/// Encodes a point cloud (kd-tree when positions are quantised): positions, normals, colours.
StatusOr<std::string> encode_draco(const PointCloud& cloud,
                                   const DracoEncodeSettings& settings = {});

/// What the Draco header and the counts ahead of the connectivity say (see the file comment).
struct DracoHeaderInfo {
  int version_major = 0;
  int version_minor = 0;
  bool is_mesh = false;    ///< encoder type: triangular mesh (else point cloud)
  int encoder_method = 0;  ///< 0 sequential; 1 edgebreaker (mesh) or kd-tree (point cloud)
  bool has_metadata = false;
  int edgebreaker_traversal = -1;  ///< 0 standard, 1 predictive, 2 valence; -1 n/a
  int64_t face_count = -1;         ///< meshes: exact
  /// Sequential mesh and point cloud: the exact point count. Edgebreaker: the encoded position
  /// vertices (decoded points may be more, up to 3 x faces).
  int64_t vertex_count = -1;
  /// What the decoder will allocate vertex tables for (edgebreaker: vertices + split symbols).
  int64_t allocated_vertex_count = -1;
  bool vertex_count_is_point_count = false;
};

/// Parses the header, metadata and leading counts without decoding anything. Fails on a
/// malformed or truncated header. Does not check caps: see check_draco_header.
StatusOr<DracoHeaderInfo> inspect_draco(std::string_view bytes);

/// Rejects counts beyond `limits` or more elements per compressed byte than
/// limits.draco_max_elements_per_byte. `byte_size` is the whole buffer's size.
Status check_draco_header(const DracoHeaderInfo& info, size_t byte_size, const IoLimits& limits);

/// inspect_draco + check_draco_header, then Draco's decoder, then conversion and validate_mesh /
/// validate_point_cloud. Mesh vertices are Draco's position values (so points that Draco split
/// at UV seams are welded again, and UVs become seam-aware uvs/uv_faces).
StatusOr<Scan> decode_draco(std::string_view bytes, const IoLimits& limits = {});

}  // namespace scanrig
