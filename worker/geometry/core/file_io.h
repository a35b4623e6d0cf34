#pragma once
// The one read-whole-file helper and the one write-whole-file pair: a file's bytes as a string,
// with a size cap checked before a byte is read; a string written as a file, in place or through
// a temporary renamed over it; failures in the project's error model (core/status.h).
//
//   SCANRIG_ASSIGN_OR_RETURN(const std::string text, read_file(path, 16 << 20));
//   SCANRIG_RETURN_IF_ERROR(write_file_atomically(dir + "/report.json", report.dump(1)));
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "core/status.h"

namespace scanrig {

/// The whole file at `path`. NotFound when it does not exist or cannot be read ("cannot read
/// 'PATH': why"); ResourceExhausted when it is larger than `max_bytes` ("'PATH' is N bytes,
/// over the cap of M").
StatusOr<std::string> read_file(const std::string& path,
                                int64_t max_bytes = std::numeric_limits<int64_t>::max());

/// Writes `bytes` as the file at `path`, created or truncated. PermissionDenied when it cannot be
/// created ("cannot write 'PATH': why"); DataLoss when a write fails (a full disk).
Status write_file(const std::string& path, std::string_view bytes);

/// The same through 'PATH.tmp', renamed over `path` once complete: a reader (another process, a
/// later run) finds the old file or the whole new one, never a part. The temporary is removed
/// when the write fails.
Status write_file_atomically(const std::string& path, std::string_view bytes);

/// The same for `size` bytes at `data` (an encoded image, a glb buffer).
inline Status write_file_atomically(const std::string& path, const void* data, size_t size) {
  return write_file_atomically(path, std::string_view(static_cast<const char*>(data), size));
}

}  // namespace scanrig
