#pragma once
// Shared by the libFuzzer entries (tests/fuzz/README.md): the input as bytes, the small caps
// that keep one iteration fast whatever a header claims, and a scratch file for the readers
// that take a path (OpenImageIO, the template's glb + sidecar).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>

#include "io/scan.h"

namespace scanrig::fuzz {

inline std::string_view bytes_of(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

inline IoLimits small_limits() {
  IoLimits limits;
  limits.geometry.max_vertices = 1 << 20;
  limits.geometry.max_faces = 1 << 21;
  return limits;
}

/// A file of this process's own in /dev/shm (or /tmp), rewritten with each input.
inline std::string scratch_file(std::string_view bytes, const std::string& suffix) {
  static const std::string dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  const std::string path = dir + "/scanrig_fuzz_" + std::to_string(getpid()) + suffix;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size());
  return path;
}

}  // namespace scanrig::fuzz
