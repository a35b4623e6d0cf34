#include "worker/daemon/scan_precheck.h"

#include <string>

#include "io/draco_preamble.h"

namespace scanrig::worker {

Status precheck_draco(std::string_view head, int64_t size_bytes, const PrecheckLimits& limits) {
  if (size_bytes > limits.max_scan_bytes) {
    return absl::ResourceExhaustedError("scan of " + std::to_string(size_bytes) +
                                        " bytes exceeds the worker's limit of " +
                                        std::to_string(limits.max_scan_bytes));
  }
  // The preamble's checks are the point here; the counts are the child's to inspect.
  SCANRIG_RETURN_IF_ERROR(parse_draco_preamble(head.substr(0, kDracoPreambleBytes)).status());
  if (size_bytes == static_cast<int64_t>(kDracoPreambleBytes)) {
    return absl::InvalidArgumentError("Draco header without any geometry");
  }
  return absl::OkStatus();
}

}  // namespace scanrig::worker
