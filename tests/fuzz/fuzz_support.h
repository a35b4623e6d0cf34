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

/// The prefix of this process's own scratch files, in /dev/shm (memory) if writable, else /tmp.
inline const std::string& scratch_prefix() {
  static const std::string prefix =
      std::string(access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp") + "/scanrig_fuzz_" +
      std::to_string(getpid());
  return prefix;
}

/// A file of this process's own, rewritten with each input.
inline std::string scratch_file(std::string_view bytes, const std::string& suffix) {
  const std::string path = scratch_prefix() + suffix;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size());
  return path;
}

}  // namespace scanrig::fuzz
