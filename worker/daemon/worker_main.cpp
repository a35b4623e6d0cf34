// scanrig-worker: leases jobs from a front end and runs each attempt in a job runner process
// (scanrig-runner, docs/job_protocol.md).
//
//   SCANRIG_TOKEN=... scanrig-worker --server 127.0.0.1:7443
//
// SIGTERM or SIGINT: the job in progress is stopped and given back (a retryable failure), then
// the worker exits 0.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "core/log.h"
#include "worker/daemon/worker_loop.h"

namespace {

std::string sibling(const std::string& relative) {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? relative : (exe.parent_path() / relative).lexically_normal().string();
}

}  // namespace

int main(int argc, char** argv) {
  using scanrig::worker::WorkerSettings;
  CLI::App app{"scanrig-worker: runs scanrig jobs leased from a front end"};
  WorkerSettings s;
  s.runner_exe = sibling("scanrig-runner");
  std::string log_level = "info";
  int64_t memory_mb = s.limits.address_space_bytes >> 20;
  app.add_option("--server", s.server, "front end address, host:port")->capture_default_str();
  app.add_option("--token", s.token, "worker bearer token (default: $SCANRIG_TOKEN)");
  app.add_option("--tls-ca", s.tls_ca_file, "PEM root certificate: connect with TLS");
  app.add_option("--tls-cert", s.tls_cert_file,
                 "PEM client certificate, for a front end that asks workers for one (mTLS)");
  app.add_option("--tls-key", s.tls_key_file, "the client certificate's PEM private key");
  app.add_option("--runner", s.runner_exe, "the job runner executable (scanrig-runner)")
      ->capture_default_str();
  app.add_option("--work-dir", s.work_dir, "folder for per-job files")->capture_default_str();
  app.add_option("--worker-id", s.worker_id, "name in logs and lease records (default host:pid)");
  app.add_option("--max-memory-mb", memory_mb, "address-space limit of the job runner, MiB")
      ->capture_default_str();
  app.add_option("--max-cpu-seconds", s.limits.cpu_seconds, "CPU-time limit of the job runner, s")
      ->capture_default_str();
  app.add_option("--max-wall-seconds", s.max_wall_seconds, "wall-clock limit of one job, s")
      ->capture_default_str();
  app.add_option("--max-silent-seconds", s.max_silent_seconds,
                 "stop a job whose pipeline reports no progress for this long, s")
      ->capture_default_str();
  app.add_option("--lease-wait-ms", s.lease_wait_ms, "long-poll length, ms")->capture_default_str();
  app.add_option("--pipeline-until", s.pipeline_until,
                 "stop each job's pipeline after this stage (fast test mode; default: all)");
  app.add_option("--max-jobs", s.max_jobs, "exit after this many jobs (0 = never)");
  app.add_flag("--keep-work", s.keep_work, "keep each job's folder");
  app.add_option("--metrics-listen", s.metrics_listen,
                 "host:port of the Prometheus /metrics endpoint (port 0 picks a free one, "
                 "written to WORK/metrics.addr; default: none)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (!scanrig::set_log_level_or_complain(log_level, "scanrig-worker")) return 2;
  s.limits.address_space_bytes = memory_mb << 20;
  if (s.token.empty()) {
    if (const char* env = std::getenv("SCANRIG_TOKEN")) s.token = env;
  }
  if (s.token.empty()) {
    std::fprintf(stderr, "scanrig-worker: no token (use --token or $SCANRIG_TOKEN)\n");
    return 2;
  }

  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  std::atomic<bool> stop{false};
  scanrig::worker::Worker worker(s);
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    spdlog::info("worker received {}, stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    stop = true;
    worker.wake();
  });
  const scanrig::Status st = worker.run(stop);
  if (!stop.load()) {
    pthread_kill(waiter.native_handle(), SIGTERM);  // ends the waiter's sigwait
  }
  waiter.join();
  if (!st.ok()) {
    std::fprintf(stderr, "scanrig-worker: %s\n", std::string(st.message()).c_str());
    return 1;
  }
  return 0;
}
