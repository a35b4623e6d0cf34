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

/// InvalidArgument naming the problem when the bytes are not a plausible Draco scan.
Status precheck_draco(std::string_view bytes, const PrecheckLimits& limits = {});

}  // namespace scanrig::worker
