#include "proto/contract/job_contract.h"

namespace scanrig::service {

bool is_retryable_code(std::string_view code) {
  return !(code == "INVALID_ARGUMENT" || code == "FAILED_PRECONDITION" || code == "NOT_FOUND" ||
           code == "RESOURCE_EXHAUSTED" || code == "CANCELLED");
}

}  // namespace scanrig::service
