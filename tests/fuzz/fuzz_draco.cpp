// libFuzzer entry for a Draco scan as the service reads it (tests/fuzz/README.md): the worker's
// pre-check of the raw bytes (worker/daemon/scan_precheck.h), then the child's decode, then the
// decode stage's extent check (io/scan_extent.h), which every later stage relies on.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "io/draco_io.h"
#include "io/scan_extent.h"
#include "worker/daemon/scan_precheck.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = scanrig::fuzz::bytes_of(data, size);
  if (!scanrig::worker::precheck_draco(bytes).ok()) return 0;
  auto scan = scanrig::decode_draco(bytes, scanrig::fuzz::small_limits());
  if (scan.ok()) (void)scanrig::bound_scan_extent(*scan);
  return 0;
}
