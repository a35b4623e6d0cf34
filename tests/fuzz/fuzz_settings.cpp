// libFuzzer entry for a job's settings document as the front end and `scanrig run` parse and
// validate it (tests/fuzz/README.md); an accepted document must print back to JSON.
#include <cstddef>
#include <cstdint>

#include "fuzz/fuzz_support.h"
#include "pipeline/settings.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  scanrig::PipelineSettings settings;
  if (scanrig::apply_settings_json(scanrig::fuzz::bytes_of(data, size), &settings).ok()) {
    (void)scanrig::settings_to_json(settings);
  }
  return 0;
}
