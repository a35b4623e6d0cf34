#pragma once
// The one read-whole-file helper: a file's bytes as a string, with a size cap checked before a
// byte is read, and failures in the project's error model (core/status.h).
//
//   SCANRIG_ASSIGN_OR_RETURN(const std::string text, read_file(path, 16 << 20));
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

}  // namespace scanrig
