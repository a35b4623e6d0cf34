// scanrig-runner: runs one attempt of a job for the worker daemon that started it
// (docs/job_protocol.md). It reads a RunnerRequest frame from stdin, sends a hello, the
// pipeline's progress and one outcome as RunnerEvent frames on fd 3, and exits 0 once the
// outcome is sent. The pipeline is run_pipeline (worker/geometry/pipeline/run.h), the function
// `scanrig run` calls, so a job through the service and a local run are the same computation.
//
//   scanrig-runner < request.frame 3> events   # started by scanrig-worker, never by hand
//
// Exit codes: 0 an outcome was sent (whatever it says); 2 the request was unreadable, of
// another protocol version, or fd 3 is not writable (the reason on stderr). Anything else (a
// signal, a resource limit) is a crash, and the worker says so.
#include <unistd.h>

#include <cstdio>
#include <mutex>
#include <string>

#include "pipeline/run.h"
#include "proto/contract/level_report_proto.h"
#include "scanrig/v1/job_runner.pb.h"
#include "worker/runner/runner_protocol.h"

namespace {

namespace v1 = scanrig::v1;
using scanrig::worker::kRunnerEventFd;
using scanrig::worker::write_frame;

constexpr int kExitProtocol = 2;

scanrig::PipelineRequest to_pipeline_request(const v1::RunnerRequest& r) {
  return {.scan_path = r.scan_path(),
          .landmarks_path = r.landmarks_path(),
          .template_name = r.template_name(),
          .makehuman_dir = "",  // $SCANRIG_MAKEHUMAN_DIR of the worker's environment
          .out_dir = r.out_dir(),
          .settings_json = r.settings_json(),
          .last_stage = r.last_stage()};
}

v1::RunnerEvent outcome_event(const scanrig::StatusOr<scanrig::PipelineOutcome>& result) {
  v1::RunnerEvent event;
  v1::RunnerOutcome* outcome = event.mutable_outcome();
  outcome->set_code(absl::StatusCodeToString(result.status().code()));
  if (!result.ok()) {
    outcome->set_message(std::string(result.status().message()));
    return event;
  }
  for (const auto& row : result->levels) scanrig::service::to_proto(row, outcome->add_levels());
  for (const auto& name : result->artifacts) outcome->add_artifacts(name);
  return event;
}

int fail_protocol(const std::string& why) {
  std::fprintf(stderr, "scanrig-runner: %s\n", why.c_str());
  return kExitProtocol;
}

}  // namespace

int main() {
  const scanrig::StatusOr<v1::RunnerRequest> request = scanrig::worker::read_request(STDIN_FILENO);
  if (!request.ok()) return fail_protocol(std::string(request.status().message()));

  v1::RunnerEvent hello;
  hello.mutable_hello()->set_protocol_version(scanrig::worker::kRunnerProtocolVersion);
  if (auto st = write_frame(kRunnerEventFd, hello); !st.ok()) {
    return fail_protocol("fd 3: " + std::string(st.message()));
  }

  std::mutex write_mutex;  // one frame at a time, whatever thread reports
  scanrig::StageControl control;
  control.on_progress = [&](const scanrig::ProgressEvent& e) {
    v1::RunnerEvent event;
    event.mutable_progress()->set_stage(e.stage);
    event.mutable_progress()->set_fraction(e.fraction);
    event.mutable_progress()->set_message(e.message);
    std::lock_guard lock(write_mutex);
    (void)write_frame(kRunnerEventFd, event);  // a closed pipe: the worker is gone or stopping us
  };
  const auto result = scanrig::run_pipeline(to_pipeline_request(*request), control);
  if (!result.ok()) {
    std::fprintf(stderr, "scanrig-runner: %s: %s\n",
                 absl::StatusCodeToString(result.status().code()).c_str(),
                 std::string(result.status().message()).c_str());
  }
  std::lock_guard lock(write_mutex);
  if (auto st = write_frame(kRunnerEventFd, outcome_event(result)); !st.ok()) {
    return fail_protocol("fd 3: " + std::string(st.message()));
  }
  return 0;
}
