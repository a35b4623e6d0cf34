#pragma once
// The one read-whole-file helper: a file's bytes as a string, with a size cap checked before a
// byte is read, and failures in the project's error model (core/status.h); and its writing
// counterpart for bytes already encoded in memory.
//
//   SCANRIG_ASSIGN_OR_RETURN(const std::string text, read_file(path, 16 << 20));
//   SCANRIG_RETURN_IF_ERROR(write_file_atomically("out/map.png", png.data(), png.size()));
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "core/status.h"

namespace scanrig {

/// The whole file at `path`. NotFound when it does not exist or cannot be read ("cannot read
/// 'PATH': why"); ResourceExhausted when it is larger than `max_bytes` ("'PATH' is N bytes,
/// over the cap of M").
StatusOr<std::string> read_file(const std::string& path,
                                int64_t max_bytes = std::numeric_limits<int64_t>::max());

/// Writes `size` bytes to `path` through a temporary name beside it, then renamed, so a reader
/// sees the whole file or none. InternalError ("cannot write 'PATH': why") on failure.
Status write_file_atomically(const std::string& path, const void* data, size_t size);

}  // namespace scanrig
