#include "worker/daemon/scan_precheck.h"

#include <string>

namespace scanrig::worker {

Status precheck_draco(std::string_view bytes, const PrecheckLimits& limits) {
  if (static_cast<int64_t>(bytes.size()) > limits.max_scan_bytes) {
    return absl::ResourceExhaustedError("scan of " + std::to_string(bytes.size()) +
                                        " bytes exceeds the worker's limit of " +
                                        std::to_string(limits.max_scan_bytes));
  }
  // Draco header: "DRACO", major, minor, encoder type, encoder method, flags (uint16).
  constexpr size_t kHeaderBytes = 11;
  if (bytes.size() < kHeaderBytes || bytes.substr(0, 5) != "DRACO") {
    return absl::InvalidArgumentError("scan is not a Draco file (no 'DRACO' header)");
  }
  const auto major = static_cast<unsigned char>(bytes[5]);
  const auto minor = static_cast<unsigned char>(bytes[6]);
  const auto type = static_cast<unsigned char>(bytes[7]);
  const auto method = static_cast<unsigned char>(bytes[8]);
  if (major < 1 || major > 2 || (major == 2 && minor > 2 && type == 1) || minor > 3) {
    return absl::InvalidArgumentError("scan: unsupported Draco bitstream version " +
                                      std::to_string(major) + "." + std::to_string(minor));
  }
  if (type != 0 && type != 1) {
    return absl::InvalidArgumentError("scan: Draco encoder type " + std::to_string(type) +
                                      " is neither a point cloud (0) nor a mesh (1)");
  }
  if (method > 1) {
    return absl::InvalidArgumentError("scan: unknown Draco encoder method " +
                                      std::to_string(method));
  }
  if (bytes.size() == kHeaderBytes) {
    return absl::InvalidArgumentError("scan: Draco header without any geometry");
  }
  return absl::OkStatus();
}

}  // namespace scanrig::worker
