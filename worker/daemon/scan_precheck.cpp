#include "worker/daemon/scan_precheck.h"

#include <string>

#include "io/draco_preamble.h"

namespace scanrig::worker {

Status precheck_draco(std::string_view bytes, const PrecheckLimits& limits) {
  if (static_cast<int64_t>(bytes.size()) > limits.max_scan_bytes) {
    return absl::ResourceExhaustedError("scan of " + std::to_string(bytes.size()) +
                                        " bytes exceeds the worker's limit of " +
                                        std::to_string(limits.max_scan_bytes));
  }
  // The preamble's checks are the point here; the counts are the child's to inspect.
  SCANRIG_RETURN_IF_ERROR(parse_draco_preamble(bytes).status());
  if (bytes.size() == kDracoPreambleBytes) {
    return absl::InvalidArgumentError("Draco header without any geometry");
  }
  return absl::OkStatus();
}

}  // namespace scanrig::worker
