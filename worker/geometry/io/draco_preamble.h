#pragma once
// The fixed 11-byte preamble of a Draco file: "DRACO", bitstream version (major, minor), encoder
// type (0 point cloud, 1 mesh), encoder method (0 sequential, 1 edgebreaker / kd-tree) and the
// flags (uint16, little-endian; 0x8000 = metadata). Header-only and dependency-free, so that the
// worker daemon, which links no geometry, applies the same check before it spawns the child that
// decodes (worker/daemon/scan_precheck), and io/draco_io's inspect_draco starts from it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace scanrig {

struct DracoPreamble {
  int version_major = 0;
  int version_minor = 0;
  bool is_mesh = false;
  int encoder_method = 0;
  uint16_t flags = 0;
};

inline constexpr size_t kDracoPreambleBytes = 11;

/// Parses and checks the preamble: the magic, a bitstream version this Draco (1.5) decodes
/// (meshes up to 2.2, point clouds up to 2.3), a known encoder type and method. Errors
/// (InvalidArgument) name what is wrong.
inline StatusOr<DracoPreamble> parse_draco_preamble(std::string_view bytes) {
  if (bytes.size() < 5 || bytes.substr(0, 5) != "DRACO") {
    return absl::InvalidArgumentError("not a Draco file: it does not start with 'DRACO'");
  }
  if (bytes.size() < kDracoPreambleBytes) {
    return absl::InvalidArgumentError("Draco header is truncated");
  }
  auto byte = [&](size_t i) { return static_cast<int>(static_cast<unsigned char>(bytes[i])); };
  DracoPreamble p;
  p.version_major = byte(5);
  p.version_minor = byte(6);
  const int type = byte(7);
  p.encoder_method = byte(8);
  p.flags = static_cast<uint16_t>(byte(9) | (byte(10) << 8));
  if (type > 1) {
    return absl::InvalidArgumentError("Draco encoder type " + std::to_string(type) +
                                      " is neither a point cloud nor a mesh");
  }
  p.is_mesh = type == 1;
  const int max_major = 2, max_minor = p.is_mesh ? 2 : 3;
  if (p.version_major < 1 || p.version_major > max_major ||
      (p.version_major == max_major && p.version_minor > max_minor)) {
    return absl::InvalidArgumentError("Draco bitstream version " + std::to_string(p.version_major) +
                                      "." + std::to_string(p.version_minor) + " is not supported");
  }
  if (p.encoder_method > 1) {
    return absl::InvalidArgumentError("Draco encoder method " + std::to_string(p.encoder_method) +
                                      " is unknown");
  }
  return p;
}

}  // namespace scanrig
