#include "server/submit_header.h"

#include "proto/contract/job_contract.h"

namespace scanrig::service {

SubmitSpec submit_spec_from_header(const v1::SubmitJobHeader& h) {
  SubmitSpec spec;
  spec.template_name =
      h.template_name().empty() ? std::string(kDefaultTemplate) : h.template_name();
  spec.settings_json = h.settings_json();
  spec.landmarks_json = h.landmarks_json();
  spec.scan_size = h.scan_size();
  spec.scan_digest = BlobDigest(h.scan_sha256());
  spec.idempotency_key = h.idempotency_key();
  return spec;
}

}  // namespace scanrig::service
