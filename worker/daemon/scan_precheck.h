#pragma once
// The worker's check of a scan before any decoder sees it (docs/job_protocol.md): the bytes must be
// the ones submitted (size and SHA-256), start with a Draco header the decoder supports, and
// stay under the size cap. The full count checks (faces and points against caps and against
// the compressed size) run again in the child, in io/draco_io (inspect_draco), under rlimits.
#include <cstdint>
#include <string_view>

#include "core/status.h"

namespace scanrig::worker {

struct PrecheckLimits {
  int64_t max_scan_bytes = 1ll << 30;  ///< larger scans are rejected without decoding
};

/// InvalidArgument naming the problem when a scan of `size_bytes` bytes whose first bytes are
/// `head` (its Draco preamble, kDracoPreambleBytes, or all of it when shorter) is not a plausible
/// Draco scan; ResourceExhausted when it is over the cap. Only the head is looked at, so the
/// worker keeps it while the scan streams to disk instead of reading the file back.
Status precheck_draco(std::string_view head, int64_t size_bytes, const PrecheckLimits& limits = {});

/// The same for a scan wholly in memory.
inline Status precheck_draco(std::string_view bytes, const PrecheckLimits& limits = {}) {
  return precheck_draco(bytes, static_cast<int64_t>(bytes.size()), limits);
}

}  // namespace scanrig::worker
