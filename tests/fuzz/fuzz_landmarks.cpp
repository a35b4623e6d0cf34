// libFuzzer entry for landmark JSON as a client sends it (tests/fuzz/README.md).
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "model/landmarks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)scanrig::parse_landmarks_json(scanrig::fuzz::bytes_of(data, size));
  return 0;
}
