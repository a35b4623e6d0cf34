#include "server/job_streams.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "server/submit_header.h"

namespace scanrig::service {
namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

// ---- WatchJob -------------------------------------------------------------------------------

class WatchStream;

// The state of one open watch. The hub and the reactor share it; `stream` is cleared (under
// `mutex`) when gRPC is done with the reactor, so the hub never touches a deleted reactor.
struct WatchHub::Watch {
  std::mutex mutex;
  WatchStream* stream = nullptr;
  bool writing = false;   ///< a StartWrite is outstanding (one at a time)
  bool finished = false;  ///< Finish was called
  ServiceDeps deps;
  Principal who;
  JobRecord last;  ///< what the client was sent last
  v1::Job out;     ///< the message being written (alive until OnWriteDone)
  steady_clock::time_point give_up;
  StreamSlots::Slot slot;

  explicit Watch(const ServiceDeps& d) : deps(d) {}

  void finish(const grpc::Status& status);  // with `mutex` held
  void write(const JobRecord& job);         // with `mutex` held
  void poll();
  void on_write_done(bool ok);
};

class WatchStream final : public grpc::ServerWriteReactor<v1::Job> {
 public:
  explicit WatchStream(std::shared_ptr<WatchHub::Watch> watch) : watch_(std::move(watch)) {}
  void OnWriteDone(bool ok) override { watch_->on_write_done(ok); }
  void OnCancel() override {
    std::lock_guard lock(watch_->mutex);
    watch_->finish({grpc::StatusCode::CANCELLED, "watch cancelled"});
  }
  void OnDone() override {
    {
      std::lock_guard lock(watch_->mutex);
      watch_->stream = nullptr;
    }
    watch_->deps.watch_hub.remove(watch_);
    delete this;
  }

 private:
  std::shared_ptr<WatchHub::Watch> watch_;
};

void WatchHub::Watch::finish(const grpc::Status& status) {
  if (finished || stream == nullptr) return;
  finished = true;
  stream->Finish(status);
}

void WatchHub::Watch::write(const JobRecord& job) {
  to_proto(job, &out);
  last = job;
  writing = true;
  stream->StartWrite(&out);
}

void WatchHub::Watch::poll() {
  std::lock_guard lock(mutex);
  if (finished || stream == nullptr || writing) return;
  if (deps.draining.load()) return finish({grpc::StatusCode::UNAVAILABLE, "front end is draining"});
  if (steady_clock::now() > give_up) {
    return finish(
        {grpc::StatusCode::DEADLINE_EXCEEDED, "watch exceeded the server's max_watch_ms"});
  }
  auto now = deps.queue.get(who, last.id);
  if (!now.ok()) return finish(to_grpc(now.status()));
  if (now->updated_ms != last.updated_ms || now->state != last.state ||
      now->fraction != last.fraction || now->stage != last.stage) {
    write(*now);
  }
}

void WatchHub::Watch::on_write_done(bool ok) {
  std::lock_guard lock(mutex);
  writing = false;
  if (!ok) return finish(grpc::Status::OK);  // the client went away
  if (is_terminal(last.state)) return finish(grpc::Status::OK);
}

WatchHub::WatchHub(JobQueue& queue, milliseconds tick) : queue_(queue), tick_(tick) {
  thread_ = std::thread([this] { loop(); });
}

WatchHub::~WatchHub() {
  stop_ = true;
  thread_.join();
}

void WatchHub::add(const std::shared_ptr<Watch>& watch) {
  std::lock_guard lock(mutex_);
  watches_.insert(watch);
}

void WatchHub::remove(const std::shared_ptr<Watch>& watch) {
  std::lock_guard lock(mutex_);
  watches_.erase(watch);
}

size_t WatchHub::open() const {
  std::lock_guard lock(mutex_);
  return watches_.size();
}

void WatchHub::loop() {
  uint64_t version = queue_.version();
  while (!stop_.load()) {
    if (queue_.shutting_down()) {
      std::this_thread::sleep_for(milliseconds(50));  // wait_for_change no longer waits
    } else {
      version = queue_.wait_for_change(version, tick_.count());
    }
    std::vector<std::shared_ptr<Watch>> snapshot;
    {
      std::lock_guard lock(mutex_);
      snapshot.assign(watches_.begin(), watches_.end());
    }
    for (const auto& w : snapshot) w->poll();
  }
}

grpc::ServerWriteReactor<v1::Job>* start_watch(const ServiceDeps& deps,
                                               grpc::CallbackServerContext* ctx,
                                               const v1::WatchJobRequest* req) {
  auto watch = std::make_shared<WatchHub::Watch>(deps);
  auto* stream = new WatchStream(watch);
  std::lock_guard lock(watch->mutex);
  watch->stream = stream;
  auto who = authorize(ctx, deps.auth, {Role::kClient, Role::kOperator});
  if (!who.ok()) {
    watch->finish(to_grpc(who.status()));
    return stream;
  }
  auto slot = deps.watches.acquire(who->tenant);
  if (!slot.ok()) {
    watch->finish(to_grpc(slot.status()));
    return stream;
  }
  auto job = deps.queue.get(*who, JobId(req->job_id()));
  if (!job.ok()) {
    watch->finish(to_grpc(job.status()));
    return stream;
  }
  watch->who = *who;
  watch->slot = std::move(*slot);
  watch->give_up = steady_clock::now() + milliseconds(deps.config.limits.max_watch_ms);
  watch->write(*job);  // the current state first, then every change
  deps.watch_hub.add(watch);
  return stream;
}

// ---- SubmitJob ------------------------------------------------------------------------------

// Reads the header, checks it before any byte is stored, then appends chunks to a blob writer
// as they arrive. An upload idle for upload_idle_timeout_ms is finished with
// DEADLINE_EXCEEDED by the IdleCutter; the uncommitted blob is dropped with the reactor.
class SubmitStream final : public grpc::ServerReadReactor<v1::SubmitJobRequest> {
 public:
  SubmitStream(const ServiceDeps& deps, grpc::CallbackServerContext* ctx,
               v1::SubmitJobResponse* response)
      : d_(deps), ctx_(ctx), response_(response) {
    std::lock_guard lock(mutex_);
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) {
      finish(to_grpc(who.status()));
      return;
    }
    if (d_.draining.load()) {
      finish({grpc::StatusCode::UNAVAILABLE, "front end is draining"});
      return;
    }
    who_ = *who;
    const int64_t idle_ms = d_.config.limits.upload_idle_timeout_ms;
    idle_ = d_.cutter.watch(milliseconds(idle_ms), [this, idle_ms] {
      std::lock_guard l(mutex_);
      finish({grpc::StatusCode::DEADLINE_EXCEEDED,
              "the upload sent nothing for " + std::to_string(idle_ms) +
                  " ms (upload_idle_timeout_ms); nothing was stored"});
    });
    StartRead(&msg_);
  }

  void OnReadDone(bool ok) override {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    if (!ok) return end_of_stream();
    idle_.touch();
    if (Status s = header_seen_ ? take_chunk() : take_header(); !s.ok()) {
      return finish(to_grpc(s));
    }
    if (!finished_) StartRead(&msg_);
  }

  void OnDone() override {
    { std::lock_guard lock(mutex_); }  // whoever finished has let go
    delete this;
  }

 private:
  void finish(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    writer_.reset();  // an uncommitted blob's temporary file goes now
    Finish(status);
  }

  Status take_header() {
    if (!msg_.has_header()) {
      return absl::InvalidArgumentError("the first SubmitJob message must be a header");
    }
    header_seen_ = true;
    spec_ = submit_spec_from_header(msg_.header());
    SCANRIG_RETURN_IF_ERROR(check_submit(spec_, d_.config.limits, d_.config.template_names()));
    SCANRIG_ASSIGN_OR_RETURN(auto existing, d_.queue.find_idempotent(who_, spec_));
    if (existing.has_value()) {  // an idempotent retry: no need to take the bytes again
      to_proto(*existing, response_->mutable_job());
      response_->set_deduplicated(true);
      finish(grpc::Status::OK);
      return absl::OkStatus();
    }
    SCANRIG_ASSIGN_OR_RETURN(slot_, d_.uploads.acquire(who_.tenant));
    SCANRIG_ASSIGN_OR_RETURN(hold_, d_.storage.reserve(who_.tenant, spec_.scan_size));
    SCANRIG_ASSIGN_OR_RETURN(writer_, d_.blobs.begin_write(spec_.scan_size));
    return absl::OkStatus();
  }

  Status take_chunk() {
    if (!msg_.has_chunk() && msg_.has_header()) {
      return absl::InvalidArgumentError("a second header in one SubmitJob stream");
    }
    if (static_cast<int64_t>(msg_.chunk().size()) > d_.config.limits.max_chunk_bytes) {
      return absl::InvalidArgumentError(
          "a chunk of " + std::to_string(msg_.chunk().size()) + " bytes exceeds " +
          std::to_string(d_.config.limits.max_chunk_bytes) + " bytes");
    }
    d_.metrics.upload_bytes.add({"scan"}, static_cast<double>(msg_.chunk().size()));
    return writer_->append(msg_.chunk());
  }

  void end_of_stream() {
    if (ctx_->IsCancelled()) return finish({grpc::StatusCode::CANCELLED, "upload cancelled"});
    if (!header_seen_) {
      return finish(
          {grpc::StatusCode::INVALID_ARGUMENT, "the first SubmitJob message must be a header"});
    }
    auto stored = writer_->commit(spec_.scan_digest);
    if (!stored.ok()) {
      return finish(to_grpc(
          absl::Status(stored.status().code(), "scan: " + std::string(stored.status().message()))));
    }
    auto made = d_.queue.submit(who_, spec_);
    if (!made.ok()) return finish(to_grpc(made.status()));
    to_proto(made->job, response_->mutable_job());
    response_->set_deduplicated(made->deduplicated);
    spdlog::info("job={} submitted by tenant {} ({} bytes{})", made->job.id.value(),
                 who_.tenant.value(), spec_.scan_size, made->deduplicated ? ", deduplicated" : "");
    finish(grpc::Status::OK);
  }

  ServiceDeps d_;
  grpc::CallbackServerContext* ctx_;
  v1::SubmitJobResponse* response_;
  std::mutex mutex_;
  bool finished_ = false;
  bool header_seen_ = false;
  Principal who_;
  SubmitSpec spec_;
  v1::SubmitJobRequest msg_;
  StreamSlots::Slot slot_;
  StorageBudget::Hold hold_;  // until the job is stored, which then charges the bytes
  std::unique_ptr<BlobWriter> writer_;
  IdleCutter::Watch idle_;  // last: unregistered first, while the rest is still alive
};

grpc::ServerReadReactor<v1::SubmitJobRequest>* start_submit(const ServiceDeps& deps,
                                                            grpc::CallbackServerContext* ctx,
                                                            v1::SubmitJobResponse* response) {
  return new SubmitStream(deps, ctx, response);
}

// ---- GetArtifact ----------------------------------------------------------------------------

// Streams a blob one chunk per write; a slow reader holds a download slot, not a thread.
class DownloadStream final : public grpc::ServerWriteReactor<v1::GetArtifactResponse> {
 public:
  DownloadStream(const ServiceDeps& deps, grpc::CallbackServerContext* ctx,
                 const v1::GetArtifactRequest* req)
      : d_(deps) {
    std::lock_guard lock(mutex_);
    if (Status s = open(ctx, req); !s.ok()) {
      finish(to_grpc(s));
      return;
    }
    StartWrite(&msg_);
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    if (!ok) return finish(grpc::Status::OK);  // the client went away
    auto piece = reader_->read(kChunkBytes);
    if (!piece.ok()) return finish(to_grpc(piece.status()));
    if (piece->empty()) return finish(grpc::Status::OK);
    msg_.Clear();
    msg_.set_chunk(std::move(*piece));
    StartWrite(&msg_);
  }

  void OnCancel() override {
    std::lock_guard lock(mutex_);
    finish({grpc::StatusCode::CANCELLED, "download cancelled"});
  }

  void OnDone() override {
    { std::lock_guard lock(mutex_); }
    delete this;
  }

 private:
  Status open(grpc::CallbackServerContext* ctx, const v1::GetArtifactRequest* req) {
    SCANRIG_ASSIGN_OR_RETURN(Principal who,
                             authorize(ctx, d_.auth, {Role::kClient, Role::kOperator}));
    SCANRIG_ASSIGN_OR_RETURN(ArtifactRecord artifact,
                             d_.queue.artifact(who, JobId(req->job_id()), req->name()));
    SCANRIG_ASSIGN_OR_RETURN(slot_, d_.downloads.acquire(who.tenant));
    auto reader = d_.blobs.open(artifact.digest);
    if (!reader.ok()) {
      return absl::DataLossError("artifact '" + artifact.name + "' is missing from the blob store");
    }
    reader_ = std::move(*reader);
    auto* a = msg_.mutable_artifact();
    a->set_name(artifact.name);
    a->set_size(artifact.size);
    a->set_sha256(artifact.digest.value());
    return absl::OkStatus();
  }

  void finish(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    Finish(status);
  }

  ServiceDeps d_;
  std::mutex mutex_;
  bool finished_ = false;
  StreamSlots::Slot slot_;
  std::unique_ptr<BlobReader> reader_;
  v1::GetArtifactResponse msg_;
};

grpc::ServerWriteReactor<v1::GetArtifactResponse>* start_download(
    const ServiceDeps& deps, grpc::CallbackServerContext* ctx, const v1::GetArtifactRequest* req) {
  return new DownloadStream(deps, ctx, req);
}

}  // namespace scanrig::service
