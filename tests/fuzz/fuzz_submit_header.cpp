// libFuzzer entry for a SubmitJob header as the front end takes it (tests/fuzz/README.md): the
// message a client sends first, mapped to the job's spec and checked before any byte is stored
// (templates, sizes, digest, landmark JSON, the settings through every stage's validation).
#include <cstddef>
#include <cstdint>

#include "scanrig/v1/job_service.pb.h"
#include "server/limits.h"
#include "server/submit_header.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  scanrig::v1::SubmitJobHeader header;
  if (!header.ParseFromArray(data, static_cast<int>(size))) return 0;
  static const scanrig::service::ServiceLimits limits;
  (void)scanrig::service::check_submit(scanrig::service::submit_spec_from_header(header), limits,
                                       {"mannequin"});
  return 0;
}
