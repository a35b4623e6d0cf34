// libFuzzer entry for BVH motion capture as `scanrig animate` reads it (tests/fuzz/README.md).
#include <cstddef>
#include <cstdint>

#include "animate/bvh.h"
#include "fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  scanrig::BvhReadSettings settings;
  (void)scanrig::parse_bvh(scanrig::fuzz::bytes_of(data, size), settings);
  return 0;
}
