#pragma once
// The first SubmitJob message as the job's spec: the one mapping from the wire to SubmitSpec,
// used by the SubmitJob stream (server/job_streams.cpp) and by tests/fuzz's fuzz_submit_header.
#include "scanrig/v1/job_service.pb.h"
#include "server/job_queue.h"

namespace scanrig::service {

/// The fields as sent; an empty template name is the default template. Checked by check_submit.
SubmitSpec submit_spec_from_header(const v1::SubmitJobHeader& header);

}  // namespace scanrig::service
