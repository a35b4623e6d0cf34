#pragma once
// The worker daemon's loop: lease a job (long-poll), fetch and pre-check its scan, run the
// attempt in a job runner process (scanrig-runner, docs/job_protocol.md) with resource limits,
// heartbeat with the runner's progress, stop the runner when the job is cancelled or the lease
// is lost, upload the artifacts and complete with the runner's level table, or fail the attempt
// with the runner's outcome (retryable or not).
//
//   WorkerSettings settings;
//   settings.server = "127.0.0.1:7443";
//   settings.token = getenv("SCANRIG_TOKEN");
//   settings.runner_exe = "/usr/lib/scanrig/scanrig-runner";
//   std::atomic<bool> stop{false};                 // set from the SIGTERM thread
//   Worker worker(settings);
//   worker.run(stop);                              // returns after stop, job given back
//
// One job at a time; run N processes for N jobs in parallel.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "core/status.h"
#include "worker/daemon/child_runner.h"

namespace scanrig::worker {

struct WorkerSettings {
  std::string server = "127.0.0.1:7443";      ///< front end, host:port
  std::string token;                          ///< worker-role bearer token
  std::string tls_ca_file;                    ///< PEM root for TLS; "" = plaintext
  std::string tls_cert_file;                  ///< PEM client certificate (mTLS); "" = none
  std::string tls_key_file;                   ///< its private key
  std::string runner_exe = "scanrig-runner";  ///< the job runner executable (a path)
  std::string work_dir = "scanrig-work";      ///< per-job folders are made and removed here
  std::string worker_id;                      ///< "" = host:pid
  ChildLimits limits;                         ///< for the job runner
  /// Wall-clock cap of one job, s: a runner past it is killed and the attempt fails
  /// (retryable). Hung work is bounded even when CPU time is not (sleeping, blocked I/O).
  int64_t max_wall_seconds = 3600;
  /// A runner that sends no event for this long is stopped and the attempt fails
  /// (retryable), s: heartbeats alone would keep a hung pipeline's lease forever.
  int64_t max_silent_seconds = 600;
  int64_t lease_wait_ms = 10'000;  ///< long-poll length
  bool keep_work = false;          ///< keep each job's folder (debugging)
  /// The runner request's last stage: stop the pipeline after this stage ("" = all stages).
  /// A fast test mode (docs/job_protocol.md): the real lease, heartbeat, upload and complete
  /// code with a short pipeline.
  std::string pipeline_until;
  /// Stop after this many jobs (0 = never); tests and one-shot runs.
  int max_jobs = 0;
  /// host:port of the Prometheus /metrics endpoint ("" = none; port 0 picks a free one,
  /// written to work_dir/metrics.addr).
  std::string metrics_listen;
};

class Worker {
 public:
  explicit Worker(WorkerSettings settings);
  ~Worker();
  /// Runs until `stop` becomes true (checked at least every 100 ms while a job runs; a pending
  /// long-poll is cancelled). A job in progress at stop is failed as retryable.
  Status run(const std::atomic<bool>& stop);
  /// Cancels a pending long-poll (call after setting stop).
  void wake();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig::worker
