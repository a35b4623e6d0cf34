#include "worker/daemon/worker_loop.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <csignal>
#include <cstdlib>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/file_io.h"
#include "core/log.h"
#include "io/draco_preamble.h"
#include "proto/contract/job_contract.h"
#include "proto/contract/level_report_proto.h"
#include "proto/contract/sha256.h"
#include "proto/rpc_util.h"
#include "scanrig/v1/job_runner.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "telemetry/metrics_server.h"
#include "worker/daemon/scan_precheck.h"
#include "worker/daemon/worker_metrics.h"
#include "worker/runner/runner_protocol.h"

namespace scanrig::worker {
namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

namespace {

static_assert(kChildEventFd == kRunnerEventFd,
              "the runner writes its events where the child has the pipe");

// What the runner said about one attempt, from its event stream (docs/job_protocol.md).
struct RunnerReport {
  bool hello = false;
  std::optional<v1::RunnerOutcome> outcome;
  Status broken;  ///< not OK once the stream broke the protocol
};

// Takes every whole event out of `reader` into `report`; progress goes to `on_progress`.
template <typename OnProgress>
void take_events(FrameReader& reader, RunnerReport& report, OnProgress&& on_progress) {
  std::string frame;
  while (report.broken.ok() && reader.next(&frame)) {
    v1::RunnerEvent event;
    if (!event.ParseFromString(frame)) {
      report.broken = absl::DataLossError("a frame that is not a RunnerEvent");
    } else if (event.has_hello()) {
      if (event.hello().protocol_version() != kRunnerProtocolVersion) {
        report.broken = absl::FailedPreconditionError(
            "the runner speaks protocol version " +
            std::to_string(event.hello().protocol_version()) + ", this worker version " +
            std::to_string(kRunnerProtocolVersion));
      }
      report.hello = true;
    } else if (!report.hello) {
      report.broken = absl::DataLossError("an event before the hello");
    } else if (event.has_progress()) {
      on_progress(event.progress());
    } else if (event.has_outcome()) {
      report.outcome = event.outcome();
    }
  }
  if (report.broken.ok() && !reader.status().ok()) report.broken = reader.status();
}

// Heartbeats one attempt's lease from a thread of its own, from the moment the pipeline starts
// until the attempt is completed or failed, so that long uploads of the artifacts keep the
// lease as the pipeline's run does.
//
//   LeaseKeeper keeper(stub, lease, options);
//   keeper.set_progress(p);                 // sent with the next heartbeat
//   if (keeper.cancelled() || keeper.lost()) stop();
class LeaseKeeper {
 public:
  LeaseKeeper(v1::WorkerService::Stub& stub, const v1::LeaseResponse& lease,
              rpc::CallOptions options)
      : stub_(stub), options_(std::move(options)) {
    beat_.set_job_id(lease.job_id());
    beat_.set_lease_token(lease.lease_token());
    beat_.mutable_progress()->set_stage("fetch");
    interval_ = milliseconds(std::max<int64_t>(lease.heartbeat_interval_ms(), 100));
    options_.timeout = interval_ * 2;
    thread_ = std::thread([this] { loop(); });
  }
  ~LeaseKeeper() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;

  void set_progress(const v1::JobProgress& p) {
    std::lock_guard lock(mutex_);
    *beat_.mutable_progress() = p;
  }
  bool cancelled() const { return cancelled_.load(); }
  bool lost() const { return lost_.load(); }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    while (!stop_) {
      const v1::HeartbeatRequest beat = beat_;
      lock.unlock();
      v1::HeartbeatResponse hb;
      grpc::ClientContext ctx;
      rpc::prepare(ctx, options_);
      const grpc::Status st = stub_.Heartbeat(&ctx, beat, &hb);
      if (st.ok() && hb.cancelled()) cancelled_ = true;
      if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION ||
          st.error_code() == grpc::StatusCode::NOT_FOUND) {
        spdlog::warn("heartbeat: {}", st.error_message());
        lost_ = true;
      } else if (!st.ok()) {
        spdlog::warn("heartbeat: {} (will retry)", st.error_message());
      }
      lock.lock();
      if (cancelled_ || lost_) break;
      cv_.wait_for(lock, interval_, [this] { return stop_; });
    }
  }

  v1::WorkerService::Stub& stub_;
  rpc::CallOptions options_;
  milliseconds interval_{1000};
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  v1::HeartbeatRequest beat_;
  std::atomic<bool> cancelled_{false}, lost_{false};
  std::thread thread_;
};

}  // namespace

struct Worker::Impl {
  WorkerSettings s;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::WorkerService::Stub> stub;
  std::mutex lease_mutex;
  grpc::ClientContext* pending_lease = nullptr;
  int jobs_done = 0;
  int lock_fd = -1;  ///< flock on work_dir/.lock, held for the worker's life
  /// The attempt's folder as passed to the runner and as an absolute path: cut out of the
  /// messages sent to the server.
  std::vector<std::string> private_dirs;
  telemetry::MetricsRegistry registry;
  WorkerMetrics metrics{registry};
  std::unique_ptr<telemetry::MetricsServer> metrics_server;  ///< when s.metrics_listen is set
  /// How the attempt in progress ended, for metrics: fail() and complete() set it.
  const char* attempt_outcome = "abandoned";
  StageTimer stages;  ///< the attempt in progress

  Status take_work_dir();

  rpc::CallOptions options(milliseconds timeout = milliseconds(10'000), int attempts = 5) const {
    rpc::CallOptions o;
    o.token = s.token;
    o.timeout = timeout;
    o.max_attempts = attempts;
    return o;
  }

  // One attempt of a job, from the lease to Complete or Fail.
  void run_job(const v1::LeaseResponse& lease, const std::atomic<bool>& stop);
  Status fetch_input(const v1::LeaseResponse& lease, const fs::path& dest, std::string* head);
  Status upload(const v1::LeaseResponse& lease, const fs::path& file, const std::string& name);
  void fail(const v1::LeaseResponse& lease, const std::string& code, const std::string& message,
            bool retryable);
  // Uploads every file of `out` and completes the job with the runner's level table.
  void complete(const v1::LeaseResponse& lease, const fs::path& out,
                const v1::RunnerOutcome& outcome, const LeaseKeeper& keeper);
};

Worker::Worker(WorkerSettings settings) : impl_(std::make_unique<Impl>()) {
  impl_->s = std::move(settings);
  // Unique among live workers whatever name it was given: two processes started with the same
  // --worker-id (a restarted supervisor beside orphans) never share an id in lease records.
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  const std::string instance = std::string(host) + ":" + std::to_string(getpid());
  impl_->s.worker_id = impl_->s.worker_id.empty() ? instance : impl_->s.worker_id + "@" + instance;
  impl_->channel = rpc::make_channel(impl_->s.server, impl_->s.tls_ca_file, impl_->s.tls_cert_file,
                                     impl_->s.tls_key_file);
  impl_->stub = v1::WorkerService::NewStub(impl_->channel);
}

Worker::~Worker() {
  if (impl_->lock_fd >= 0) close(impl_->lock_fd);
}

// A work folder belongs to one live worker: it is locked (flock, released by the kernel when
// the process dies however it dies), and whatever a dead predecessor left in it (attempt
// folders of jobs it never finished) is removed.
Status Worker::Impl::take_work_dir() {
  std::error_code ec;
  fs::create_directories(s.work_dir, ec);
  if (ec) return absl::FailedPreconditionError("cannot create work dir " + s.work_dir);
  const fs::path lock_path = fs::path(s.work_dir) / ".lock";
  lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (lock_fd < 0) return absl::FailedPreconditionError("cannot open " + lock_path.string());
  if (flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    char holder[32] = {0};
    const ssize_t n = pread(lock_fd, holder, sizeof holder - 1, 0);
    close(lock_fd);
    lock_fd = -1;
    return absl::FailedPreconditionError(
        "work dir " + s.work_dir + " is in use by another worker" +
        (n > 0 ? " (pid " + std::string(holder, static_cast<size_t>(n)) + ")" : std::string()));
  }
  const std::string pid = std::to_string(getpid());
  if (ftruncate(lock_fd, 0) != 0 || pwrite(lock_fd, pid.data(), pid.size(), 0) < 0) {
    spdlog::warn("cannot record the pid in {}", lock_path.string());
  }
  int removed = 0;
  for (const auto& entry : fs::directory_iterator(s.work_dir, ec)) {
    if (entry.path().filename() == ".lock") continue;
    std::error_code e;
    fs::remove_all(entry.path(), e);
    ++removed;
  }
  if (removed > 0) spdlog::info("removed {} folder(s) left by an earlier worker", removed);
  return absl::OkStatus();
}

void Worker::wake() {
  std::lock_guard lock(impl_->lease_mutex);
  if (impl_->pending_lease) impl_->pending_lease->TryCancel();
}

Status Worker::run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  SCANRIG_RETURN_IF_ERROR(m.take_work_dir());
  if (!m.s.metrics_listen.empty()) {
    SCANRIG_ASSIGN_OR_RETURN(m.metrics_server,
                             telemetry::MetricsServer::start(m.s.metrics_listen, m.registry));
    // Whole or not at all, as the front end's address files: a port-0 address is found there.
    SCANRIG_RETURN_IF_ERROR(write_file_atomically(
        (fs::path(m.s.work_dir) / "metrics.addr").string(), m.metrics_server->address() + "\n"));
    spdlog::info("metrics on http://{}/metrics", m.metrics_server->address());
  }
  spdlog::info("worker {} serving {} (runner limits: {} MiB address space, {} s CPU)",
               m.s.worker_id, m.s.server, m.s.limits.address_space_bytes >> 20,
               m.s.limits.cpu_seconds);
  int failures = 0;
  while (!stop.load()) {
    v1::LeaseRequest request;
    request.set_worker_id(m.s.worker_id);
    request.set_wait_ms(m.s.lease_wait_ms);
    v1::LeaseResponse lease;
    grpc::ClientContext ctx;
    rpc::prepare(ctx, m.options(milliseconds(m.s.lease_wait_ms + 5'000)));
    {
      std::lock_guard lock(m.lease_mutex);
      m.pending_lease = &ctx;
    }
    const grpc::Status status = stop.load() ? grpc::Status(grpc::StatusCode::CANCELLED, "stop")
                                            : m.stub->Lease(&ctx, request, &lease);
    {
      std::lock_guard lock(m.lease_mutex);
      m.pending_lease = nullptr;
    }
    if (stop.load()) break;
    if (!status.ok()) {
      const auto delay = rpc::backoff_delay(std::min(failures++, 5), m.options());
      if (status.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
          status.error_code() == grpc::StatusCode::PERMISSION_DENIED) {
        return absl::PermissionDeniedError("the front end refused the worker token: " +
                                           status.error_message());
      }
      spdlog::warn("lease: {} ({}); retrying in {} ms", status.error_message(),
                   rpc::code_name(status.error_code()), delay.count() + 200);
      std::this_thread::sleep_for(delay + milliseconds(200));
      continue;
    }
    failures = 0;
    if (lease.job_id().empty()) continue;
    set_log_context("job=" + lease.job_id() + " ");
    m.metrics.busy.set({}, 1);
    m.attempt_outcome = "abandoned";
    m.stages = StageTimer();
    const auto started = steady_clock::now();
    m.run_job(lease, stop);
    m.metrics.attempts.add({m.attempt_outcome});
    m.metrics.attempt_seconds.observe(
        {}, std::chrono::duration<double>(steady_clock::now() - started).count());
    m.metrics.busy.set({}, 0);
    set_log_context("");
    if (m.s.max_jobs > 0 && ++m.jobs_done >= m.s.max_jobs) break;
  }
  spdlog::info("worker {} stopped", m.s.worker_id);
  return absl::OkStatus();
}

void Worker::Impl::fail(const v1::LeaseResponse& lease, const std::string& code,
                        const std::string& message, bool retryable) {
  v1::FailRequest request;
  request.set_job_id(lease.job_id());
  request.set_lease_token(lease.lease_token());
  request.mutable_error()->set_code(code);
  // The client gets the problem, not the worker's file layout.
  std::string text = message;
  for (const std::string& dir : private_dirs) {
    for (const std::string& prefix : {dir + "/out/", dir + "/"}) {
      for (size_t at = text.find(prefix); at != std::string::npos; at = text.find(prefix, at)) {
        text.erase(at, prefix.size());
      }
    }
  }
  request.mutable_error()->set_message(text);
  request.mutable_error()->set_retryable(retryable);
  v1::FailResponse response;
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) { return stub->Fail(&ctx, request, &response); }, options());
  if (st.ok()) {
    attempt_outcome = "failed";
    spdlog::info("attempt {} failed ({}: {}); job is now {}", lease.attempt(), code, message,
                 v1::JobState_Name(response.state()));
  } else {
    spdlog::warn("Fail not accepted: {}", st.error_message());
  }
}

// Streams the scan to `dest`, checking its size and SHA-256, and keeps its first
// kDracoPreambleBytes in `head` for the pre-check.
Status Worker::Impl::fetch_input(const v1::LeaseResponse& lease, const fs::path& dest,
                                 std::string* head) {
  head->clear();
  v1::FetchInputRequest request;
  request.set_job_id(lease.job_id());
  request.set_lease_token(lease.lease_token());
  std::ofstream out(dest, std::ios::binary | std::ios::trunc);
  service::Sha256 hash;
  int64_t received = 0;
  grpc::ClientContext ctx;
  rpc::prepare(ctx, options(milliseconds(120'000)));
  auto reader = stub->FetchInput(&ctx, request);
  v1::FetchInputResponse piece;
  while (reader->Read(&piece)) {
    received += static_cast<int64_t>(piece.chunk().size());
    if (received > lease.scan_size()) break;
    hash.update(piece.chunk());
    if (head->size() < kDracoPreambleBytes) {
      head->append(piece.chunk(), 0, kDracoPreambleBytes - head->size());
    }
    out.write(piece.chunk().data(), static_cast<std::streamsize>(piece.chunk().size()));
    metrics.fetched_bytes.add({}, static_cast<double>(piece.chunk().size()));
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) return rpc::to_absl(st);
  out.close();
  if (!out) return absl::InternalError("cannot write " + dest.string());
  if (received != lease.scan_size()) {
    return absl::DataLossError("fetched " + std::to_string(received) + " bytes of a " +
                               std::to_string(lease.scan_size()) + "-byte scan");
  }
  if (hash.finish().value() != lease.scan_sha256()) {
    return absl::DataLossError("fetched scan does not match its SHA-256");
  }
  return absl::OkStatus();
}

Status Worker::Impl::upload(const v1::LeaseResponse& lease, const fs::path& file,
                            const std::string& name) {
  SCANRIG_ASSIGN_OR_RETURN(const service::BlobDigest digest, service::sha256_of_file(file));
  const auto size = static_cast<int64_t>(fs::file_size(file));
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) {
        v1::UploadArtifactResponse response;
        auto writer = stub->UploadArtifact(&ctx, &response);
        v1::UploadArtifactRequest msg;
        auto* h = msg.mutable_header();
        h->set_job_id(lease.job_id());
        h->set_lease_token(lease.lease_token());
        h->mutable_artifact()->set_name(name);
        h->mutable_artifact()->set_size(size);
        h->mutable_artifact()->set_sha256(digest.value());
        bool ok = writer->Write(msg);
        std::ifstream in(file, std::ios::binary);
        std::string buffer(service::kChunkBytes, '\0');
        while (ok && in) {
          in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
          const auto n = static_cast<size_t>(in.gcount());
          if (n == 0) break;
          msg.Clear();
          msg.set_chunk(buffer.substr(0, n));
          ok = writer->Write(msg);
          if (ok) metrics.uploaded_bytes.add({}, static_cast<double>(n));
        }
        writer->WritesDone();
        return writer->Finish();
      },
      options(milliseconds(300'000)));
  return rpc::to_absl(st);
}

void Worker::Impl::run_job(const v1::LeaseResponse& lease, const std::atomic<bool>& stop) {
  spdlog::info("leased (attempt {}/{}), scan {} bytes, template {}", lease.attempt(),
               lease.max_attempts(), lease.scan_size(), lease.template_name());
  const fs::path dir =
      fs::path(s.work_dir) / (lease.job_id() + "-a" + std::to_string(lease.attempt()));
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir / "out", ec);
  private_dirs = {fs::absolute(dir, ec).lexically_normal().string(), dir.string()};
  struct Cleanup {
    fs::path dir;
    bool keep;
    ~Cleanup() {
      std::error_code e;
      if (!keep) fs::remove_all(dir, e);
    }
  } cleanup{dir, s.keep_work};

  const fs::path scan = dir / "scan.drc";
  std::string head;
  if (Status st = fetch_input(lease, scan, &head); !st.ok()) {
    if (st.code() == absl::StatusCode::kFailedPrecondition) {
      spdlog::warn("lease lost before the input arrived: {}", std::string(st.message()));
      return;
    }
    fail(lease, "UNAVAILABLE", "fetching the scan: " + std::string(st.message()), true);
    return;
  }
  // The scan's size and digest were checked as it arrived (fetch_input).
  if (Status st = precheck_draco(head, lease.scan_size()); !st.ok()) {
    fail(lease, absl::StatusCodeToString(st.code()), std::string(st.message()), false);
    return;
  }
  if (Status st = write_file((dir / "landmarks.json").string(), lease.landmarks_json()); !st.ok()) {
    fail(lease, "UNAVAILABLE", std::string(st.message()), true);
    return;
  }
  v1::RunnerRequest request;
  request.set_protocol_version(kRunnerProtocolVersion);
  request.set_scan_path(scan.string());
  request.set_landmarks_path((dir / "landmarks.json").string());
  request.set_template_name(lease.template_name());
  request.set_out_dir((dir / "out").string());
  request.set_settings_json(lease.settings_json());
  request.set_last_stage(s.pipeline_until);
  const fs::path request_file = dir / "request.frame";
  if (Status st = write_file(request_file.string(), encode_frame(request)); !st.ok()) {
    fail(lease, "UNAVAILABLE", std::string(st.message()), true);
    return;
  }
  auto child =
      ChildProcess::start({s.runner_exe}, s.limits, (dir / "child.log").string(), request_file);
  if (!child.ok()) {
    fail(lease, "UNAVAILABLE",
         "cannot start the job runner: " + std::string(child.status().message()), true);
    return;
  }
  spdlog::info("job runner pid {} started", (*child)->pid());

  LeaseKeeper keeper(*stub, lease, options());
  const auto wall_limit = steady_clock::now() + std::chrono::seconds(s.max_wall_seconds);
  const auto silence_limit = std::chrono::seconds(s.max_silent_seconds);
  auto last_event = steady_clock::now();
  const auto grace = milliseconds(2'000);
  FrameReader reader;
  RunnerReport report;
  auto read_events = [&] {
    const std::string bytes = (*child)->read_events();
    if (bytes.empty()) return;
    reader.append(bytes);
    last_event = steady_clock::now();
    take_events(reader, report, [&](const v1::JobProgress& p) {
      stages.on_progress(p.stage(), steady_clock::now());
      keeper.set_progress(p);
    });
  };
  while (true) {
    read_events();
    if ((*child)->poll_exit()) {
      read_events();  // what it wrote between the last read and its exit
      break;
    }
    if (!report.broken.ok()) {
      (*child)->terminate(grace);
      fail(lease, "INTERNAL",
           "the job runner broke its protocol: " + std::string(report.broken.message()), true);
      return;
    }
    if (stop.load()) {
      (*child)->terminate(grace);
      fail(lease, "UNAVAILABLE", "worker " + s.worker_id + " shut down during the job", true);
      return;
    }
    if (steady_clock::now() > wall_limit) {
      (*child)->terminate(grace);
      fail(lease, "DEADLINE_EXCEEDED",
           "pipeline ran longer than the worker's limit of " + std::to_string(s.max_wall_seconds) +
               " s",
           true);
      return;
    }
    if (steady_clock::now() - last_event > silence_limit) {
      // A hung pipeline: the lease would be kept alive by the heartbeats forever.
      (*child)->terminate(grace);
      fail(lease, "DEADLINE_EXCEEDED",
           "pipeline reported no progress for " + std::to_string(s.max_silent_seconds) +
               " s (the worker's --max-silent-seconds); stopped",
           true);
      return;
    }
    if (keeper.cancelled()) {
      spdlog::info("job cancelled: stopping the pipeline");
      (*child)->terminate(grace);
      return;
    }
    if (keeper.lost()) {
      spdlog::warn("lease lost: stopping the pipeline");
      (*child)->terminate(grace);
      return;
    }
    std::this_thread::sleep_for(milliseconds(50));
  }

  const ChildExit how = (*child)->exit_status();
  if (how.exited && how.code == 0 && report.broken.ok() && report.outcome) {
    if (report.outcome->code() == "OK") {
      complete(lease, dir / "out", *report.outcome, keeper);
    } else {
      fail(lease, report.outcome->code(), report.outcome->message(),
           service::is_retryable_code(report.outcome->code()));
    }
    return;
  }
  // Killed by a signal (a resource limit, a crash), an exit without an outcome, or a broken
  // stream: retryable, bounded by max_attempts, so a scan that kills the runner every time ends
  // FAILED.
  std::string why = "job runner " + how.describe();
  if (!report.broken.ok()) {
    why += " after breaking its protocol: " + std::string(report.broken.message());
  } else if (how.exited) {
    why += " without an outcome (see its child.log)";
  }
  if (how.signaled && (how.signal == SIGXCPU || how.signal == SIGKILL)) {
    why += " (CPU limit " + std::to_string(s.limits.cpu_seconds) + " s, or killed)";
  } else if (how.signaled && (how.signal == SIGSEGV || how.signal == SIGABRT)) {
    why += " (crash; with an address-space limit of " +
           std::to_string(s.limits.address_space_bytes >> 20) + " MiB this is often memory)";
  }
  fail(lease, "INTERNAL", why, true);
}

void Worker::Impl::complete(const v1::LeaseResponse& lease, const fs::path& out,
                            const v1::RunnerOutcome& outcome, const LeaseKeeper& keeper) {
  std::error_code ec;
  // The pipeline's stages end here; the uploads are timed as a stage of their own.
  stages.on_progress("upload", steady_clock::now());
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(out, ec)) {
    if (!entry.is_regular_file()) continue;
    names.push_back(fs::relative(entry.path(), out).generic_string());
  }
  std::sort(names.begin(), names.end());
  const auto upload_start = steady_clock::now();
  // A few uploads at once: each artifact's blob is hashed, streamed and made durable (fsync) by
  // the front end one at a time, so a lone stream leaves both ends mostly waiting on the disk.
  constexpr size_t kParallelUploads = 4;
  std::vector<Status> uploaded(names.size());
  std::vector<char> skipped(names.size(), 0);  // not sent: the lease was lost or the job cancelled
  std::atomic<size_t> next{0};
  std::atomic<bool> halted{false};  // lease lost, job cancelled, or an upload failed
  auto uploader = [&] {
    for (size_t i = next++; i < names.size() && !halted; i = next++) {
      if (keeper.lost() || keeper.cancelled()) {
        skipped[i] = 1;
        halted = true;
        continue;
      }
      uploaded[i] = upload(lease, out / names[i], names[i]);
      if (!uploaded[i].ok()) halted = true;
    }
  };
  std::vector<std::thread> threads;
  for (size_t t = 1; t < std::min(kParallelUploads, names.size()); ++t) {
    threads.emplace_back(uploader);
  }
  uploader();
  for (std::thread& t : threads) t.join();
  for (size_t i = 0; i < names.size(); ++i) {
    const Status& st = uploaded[i];
    if (skipped[i]) {
      spdlog::warn("lease lost or job cancelled during the uploads: stopping");
      return;
    }
    if (st.ok()) continue;
    if (st.code() == absl::StatusCode::kFailedPrecondition) {
      spdlog::warn("upload of {} refused: {}", names[i], std::string(st.message()));
      return;  // lease lost: another attempt owns the job now
    }
    fail(lease, "UNAVAILABLE", "uploading " + names[i] + ": " + std::string(st.message()), true);
    return;
  }
  spdlog::info("uploaded {} artifact(s) in {:.3f} s", names.size(),
               std::chrono::duration<double>(steady_clock::now() - upload_start).count());
  v1::CompleteRequest done;
  done.set_job_id(lease.job_id());
  done.set_lease_token(lease.lease_token());
  for (const auto& n : names) done.add_artifact_names(n);
  // Through the contract's row type: the runner is another process, its strings are bounded.
  for (const v1::LevelReport& level : outcome.levels()) {
    service::to_proto(service::from_proto(level), done.add_levels());
  }
  const StageDurations durations = stages.finish(steady_clock::now());
  for (const auto& [stage, seconds] : durations) {
    v1::StageDuration* d = done.add_stage_durations();
    d->set_stage(stage);
    d->set_seconds(seconds);
  }
  v1::CompleteResponse response;
  const grpc::Status st = rpc::with_retry(
      [&](grpc::ClientContext& ctx) { return stub->Complete(&ctx, done, &response); }, options());
  if (st.ok()) {
    attempt_outcome = "succeeded";
    metrics.observe_stages(durations);
    spdlog::info("completed with {} artifact(s)", names.size());
  } else {
    spdlog::warn("Complete rejected: {} ({})", st.error_message(), rpc::code_name(st.error_code()));
  }
}

}  // namespace scanrig::worker
