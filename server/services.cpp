#include "server/services.h"

#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

namespace scanrig::service {
namespace {

namespace v1 = scanrig::v1;

constexpr size_t kChunkBytes = 1 << 20;
constexpr int64_t kMaxArtifactBytes = 2ll << 30;

grpc::Status to_grpc(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

/// The caller's principal, if its token is valid and its role is one of `allowed`.
StatusOr<Principal> authorize(const grpc::ServerContext* ctx, const Authenticator& auth,
                              std::initializer_list<Role> allowed) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  const std::string value =
      it == md.end() ? std::string() : std::string(it->second.data(), it->second.size());
  SCANRIG_ASSIGN_OR_RETURN(Principal who, auth.authenticate(value));
  if (std::find(allowed.begin(), allowed.end(), who.role) == allowed.end()) {
    return absl::PermissionDeniedError("a " + std::string(role_name(who.role)) +
                                       " token may not call this method");
  }
  return who;
}

JobState from_proto(v1::JobState s) { return static_cast<JobState>(static_cast<int>(s)); }

v1::JobState state_to_proto(JobState s) { return static_cast<v1::JobState>(static_cast<int>(s)); }

bool valid_artifact_name(const std::string& name) {
  if (name.empty() || name.size() > 128 || name == "." || name == "..") return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

class JobServiceImpl final : public v1::JobService::Service {
 public:
  explicit JobServiceImpl(ServiceDeps deps) : d_(deps) {}

  grpc::Status SubmitJob(grpc::ServerContext* ctx, grpc::ServerReader<v1::SubmitJobRequest>* reader,
                         v1::SubmitJobResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    if (d_.draining.load()) return {grpc::StatusCode::UNAVAILABLE, "front end is draining"};
    v1::SubmitJobRequest msg;
    if (!reader->Read(&msg) || !msg.has_header()) {
      return {grpc::StatusCode::INVALID_ARGUMENT, "the first SubmitJob message must be a header"};
    }
    const v1::SubmitJobHeader& h = msg.header();
    SubmitSpec spec;
    spec.template_name = h.template_name().empty() ? "mannequin" : h.template_name();
    spec.settings_json = h.settings_json();
    spec.landmarks_json = h.landmarks_json();
    spec.scan_size = h.scan_size();
    spec.scan_digest = BlobDigest(h.scan_sha256());
    spec.idempotency_key = h.idempotency_key();
    if (Status s = check_submit(spec, d_.config.limits, d_.config.template_names()); !s.ok()) {
      return to_grpc(s);
    }
    auto existing = d_.queue.find_idempotent(*who, spec);
    if (!existing.ok()) return to_grpc(existing.status());
    if (existing->has_value()) {  // an idempotent retry: no need to take the bytes again
      to_proto(**existing, response->mutable_job());
      response->set_deduplicated(true);
      return grpc::Status::OK;
    }
    auto slot = d_.uploads.acquire(who->tenant);
    if (!slot.ok()) return to_grpc(slot.status());
    auto writer = d_.blobs.begin_write(spec.scan_size);
    if (!writer.ok()) return to_grpc(writer.status());
    while (reader->Read(&msg)) {
      if (!msg.has_chunk() && msg.has_header()) {
        return {grpc::StatusCode::INVALID_ARGUMENT, "a second header in one SubmitJob stream"};
      }
      if (static_cast<int64_t>(msg.chunk().size()) > d_.config.limits.max_chunk_bytes) {
        return {grpc::StatusCode::INVALID_ARGUMENT,
                "a chunk of " + std::to_string(msg.chunk().size()) + " bytes exceeds 1 MiB"};
      }
      if (Status s = (*writer)->append(msg.chunk()); !s.ok()) return to_grpc(s);
    }
    if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "upload cancelled by client"};
    auto stored = (*writer)->commit(spec.scan_digest);
    if (!stored.ok()) {
      return to_grpc(
          absl::Status(stored.status().code(), "scan: " + std::string(stored.status().message())));
    }
    auto made = d_.queue.submit(*who, spec);
    if (!made.ok()) return to_grpc(made.status());
    to_proto(made->job, response->mutable_job());
    response->set_deduplicated(made->deduplicated);
    spdlog::info("job={} submitted by tenant {} ({} bytes{})", made->job.id.value(),
                 who->tenant.value(), spec.scan_size, made->deduplicated ? ", deduplicated" : "");
    return grpc::Status::OK;
  }

  grpc::Status GetJob(grpc::ServerContext* ctx, const v1::GetJobRequest* req,
                      v1::Job* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    auto job = d_.queue.get(*who, JobId(req->job_id()));
    if (!job.ok()) return to_grpc(job.status());
    to_proto(*job, response);
    return grpc::Status::OK;
  }

  grpc::Status WatchJob(grpc::ServerContext* ctx, const v1::WatchJobRequest* req,
                        grpc::ServerWriter<v1::Job>* writer) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    const auto give_up =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(d_.config.limits.max_watch_ms);
    uint64_t version = d_.queue.version();
    auto job = d_.queue.get(*who, JobId(req->job_id()));
    if (!job.ok()) return to_grpc(job.status());
    v1::Job out;
    to_proto(*job, &out);
    if (!writer->Write(out)) return grpc::Status::OK;
    while (!is_terminal(job->state)) {
      if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "watch cancelled"};
      if (d_.draining.load()) return {grpc::StatusCode::UNAVAILABLE, "front end is draining"};
      if (std::chrono::steady_clock::now() > give_up) {
        return {grpc::StatusCode::DEADLINE_EXCEEDED, "watch exceeded the server's max_watch_ms"};
      }
      version = d_.queue.wait_for_change(version, 500);
      auto now = d_.queue.get(*who, job->id);
      if (!now.ok()) return to_grpc(now.status());
      if (now->updated_ms != job->updated_ms || now->state != job->state ||
          now->fraction != job->fraction || now->stage != job->stage) {
        to_proto(*now, &out);
        if (!writer->Write(out)) return grpc::Status::OK;
      }
      job = std::move(now);
    }
    return grpc::Status::OK;
  }

  grpc::Status ListJobs(grpc::ServerContext* ctx, const v1::ListJobsRequest* req,
                        v1::ListJobsResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    std::optional<JobState> state;
    if (req->state() != v1::JOB_STATE_UNSPECIFIED) state = from_proto(req->state());
    std::string next;
    auto jobs = d_.queue.list(*who, state, req->page_size(), req->page_token(), &next);
    if (!jobs.ok()) return to_grpc(jobs.status());
    for (const auto& j : *jobs) to_proto(j, response->add_jobs());
    response->set_next_page_token(next);
    return grpc::Status::OK;
  }

  grpc::Status CancelJob(grpc::ServerContext* ctx, const v1::CancelJobRequest* req,
                         v1::CancelJobResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    auto outcome = d_.queue.cancel(*who, JobId(req->job_id()));
    if (!outcome.ok()) return to_grpc(outcome.status());
    to_proto(outcome->job, response->mutable_job());
    response->set_was_terminal(outcome->was_terminal);
    if (!outcome->was_terminal) spdlog::info("job={} cancelled", req->job_id());
    return grpc::Status::OK;
  }

  grpc::Status GetArtifact(grpc::ServerContext* ctx, const v1::GetArtifactRequest* req,
                           grpc::ServerWriter<v1::GetArtifactResponse>* writer) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    auto job = d_.queue.get(*who, JobId(req->job_id()));
    if (!job.ok()) return to_grpc(job.status());
    if (job->state != JobState::kSucceeded) {
      return {grpc::StatusCode::FAILED_PRECONDITION,
              "job " + job->id.value() + " is " + std::string(state_name(job->state)) +
                  "; artifacts exist only once it SUCCEEDED"};
    }
    auto it = std::find_if(job->artifacts.begin(), job->artifacts.end(),
                           [&](const ArtifactRecord& a) { return a.name == req->name(); });
    if (it == job->artifacts.end()) {
      return {grpc::StatusCode::NOT_FOUND,
              "job " + job->id.value() + " has no artifact '" + req->name().substr(0, 128) + "'"};
    }
    return stream_blob(d_.blobs, *it, writer);
  }

  grpc::Status ListTemplates(grpc::ServerContext* ctx, const v1::ListTemplatesRequest*,
                             v1::ListTemplatesResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    for (const auto& t : d_.config.templates) {
      auto* info = response->add_templates();
      info->set_name(t.name);
      info->set_description(t.description);
    }
    return grpc::Status::OK;
  }

 private:
  static grpc::Status stream_blob(BlobStore& blobs, const ArtifactRecord& artifact,
                                  grpc::ServerWriter<v1::GetArtifactResponse>* writer) {
    auto reader = blobs.open(artifact.digest);
    if (!reader.ok()) {
      return {grpc::StatusCode::DATA_LOSS, "artifact '" + artifact.name +
                                               "' is missing from "
                                               "the blob store"};
    }
    v1::GetArtifactResponse msg;
    auto* a = msg.mutable_artifact();
    a->set_name(artifact.name);
    a->set_size(artifact.size);
    a->set_sha256(artifact.digest.value());
    if (!writer->Write(msg)) return grpc::Status::OK;
    while (true) {
      auto piece = (*reader)->read(kChunkBytes);
      if (!piece.ok()) return to_grpc(piece.status());
      if (piece->empty()) break;
      msg.Clear();
      msg.set_chunk(std::move(*piece));
      if (!writer->Write(msg)) break;
    }
    return grpc::Status::OK;
  }

  ServiceDeps d_;
};

class WorkerServiceImpl final : public v1::WorkerService::Service {
 public:
  explicit WorkerServiceImpl(ServiceDeps deps) : d_(deps) {}

  grpc::Status Lease(grpc::ServerContext* ctx, const v1::LeaseRequest* req,
                     v1::LeaseResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    int64_t wait = req->wait_ms();
    // Answer before the caller's deadline, so an empty lease is an answer, not an error.
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          ctx->deadline() - std::chrono::system_clock::now())
                          .count();
    wait = std::min<int64_t>(wait, left - 500);
    auto lease =
        d_.queue.lease(WorkerId(req->worker_id().substr(0, 128)), std::max<int64_t>(wait, 0));
    if (!lease.ok()) return to_grpc(lease.status());
    if (!lease->has_value()) return grpc::Status::OK;
    const JobRecord& j = (*lease)->job;
    response->set_job_id(j.id.value());
    response->set_attempt(j.attempt);
    response->set_lease_token(j.lease_token.value());
    response->set_lease_ttl_ms((*lease)->lease_ttl_ms);
    response->set_heartbeat_interval_ms((*lease)->heartbeat_interval_ms);
    response->set_template_name(j.template_name);
    response->set_settings_json(j.settings_json);
    response->set_landmarks_json(j.landmarks_json);
    response->set_scan_size(j.scan_size);
    response->set_scan_sha256(j.scan_digest.value());
    response->set_max_attempts(j.max_attempts);
    spdlog::info("job={} leased to {} (attempt {}/{})", j.id.value(), req->worker_id(), j.attempt,
                 j.max_attempts);
    return grpc::Status::OK;
  }

  grpc::Status Heartbeat(grpc::ServerContext* ctx, const v1::HeartbeatRequest* req,
                         v1::HeartbeatResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    ProgressUpdate p{req->progress().stage(), req->progress().fraction(),
                     req->progress().message()};
    auto outcome = d_.queue.heartbeat(JobId(req->job_id()), LeaseToken(req->lease_token()), p);
    if (!outcome.ok()) return to_grpc(outcome.status());
    response->set_lease_expires_ms(outcome->lease_expires_ms);
    response->set_cancelled(outcome->cancelled);
    return grpc::Status::OK;
  }

  grpc::Status FetchInput(grpc::ServerContext* ctx, const v1::FetchInputRequest* req,
                          grpc::ServerWriter<v1::FetchInputResponse>* writer) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    auto job = d_.queue.check_lease(JobId(req->job_id()), LeaseToken(req->lease_token()));
    if (!job.ok()) return to_grpc(job.status());
    auto reader = d_.blobs.open(job->scan_digest);
    if (!reader.ok()) return {grpc::StatusCode::DATA_LOSS, "the job's scan is missing"};
    if (req->offset() < 0 || req->offset() > job->scan_size) {
      return {grpc::StatusCode::OUT_OF_RANGE, "offset beyond the scan's size"};
    }
    if (Status s = (*reader)->seek(req->offset()); !s.ok()) return to_grpc(s);
    v1::FetchInputResponse msg;
    while (true) {
      auto piece = (*reader)->read(kChunkBytes);
      if (!piece.ok()) return to_grpc(piece.status());
      if (piece->empty()) break;
      msg.set_chunk(std::move(*piece));
      if (!writer->Write(msg)) break;
    }
    return grpc::Status::OK;
  }

  grpc::Status UploadArtifact(grpc::ServerContext* ctx,
                              grpc::ServerReader<v1::UploadArtifactRequest>* reader,
                              v1::UploadArtifactResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    v1::UploadArtifactRequest msg;
    if (!reader->Read(&msg) || !msg.has_header()) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "the first UploadArtifact message must be a header"};
    }
    const JobId id(msg.header().job_id());
    const LeaseToken token(msg.header().lease_token());
    const v1::Artifact declared = msg.header().artifact();
    if (!valid_artifact_name(declared.name())) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "artifact name must be 1-128 characters of [A-Za-z0-9._-]"};
    }
    if (declared.size() < 0 || declared.size() > kMaxArtifactBytes) {
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "artifact larger than 2 GiB"};
    }
    if (auto lease = d_.queue.check_lease(id, token); !lease.ok()) return to_grpc(lease.status());
    auto writer = d_.blobs.begin_write(declared.size());
    if (!writer.ok()) return to_grpc(writer.status());
    while (reader->Read(&msg)) {
      if (msg.chunk().size() > kChunkBytes) {
        return {grpc::StatusCode::INVALID_ARGUMENT, "a chunk exceeds 1 MiB"};
      }
      if (Status s = (*writer)->append(msg.chunk()); !s.ok()) return to_grpc(s);
    }
    if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "upload cancelled"};
    auto stored = (*writer)->commit(BlobDigest(declared.sha256()));
    if (!stored.ok()) return to_grpc(stored.status());
    const ArtifactRecord record{declared.name(), stored->size, stored->digest};
    if (Status s = d_.queue.add_artifact(id, token, record); !s.ok()) return to_grpc(s);
    *response->mutable_artifact() = declared;
    response->set_already_stored(stored->already_stored);
    return grpc::Status::OK;
  }

  grpc::Status Complete(grpc::ServerContext* ctx, const v1::CompleteRequest* req,
                        v1::CompleteResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    std::vector<std::string> names(req->artifact_names().begin(), req->artifact_names().end());
    std::vector<LevelRecord> levels;
    for (const auto& l : req->levels()) {
      LevelRecord r;
      r.level = l.level();
      r.name = l.name().substr(0, 64);
      for (const auto& [k, v] : l.metrics()) r.metrics[k] = v;
      levels.push_back(std::move(r));
    }
    auto job =
        d_.queue.complete(JobId(req->job_id()), LeaseToken(req->lease_token()), names, levels);
    if (!job.ok()) {
      spdlog::warn("job={} Complete rejected: {}", req->job_id(),
                   std::string(job.status().message()));
      return to_grpc(job.status());
    }
    to_proto(*job, response->mutable_job());
    spdlog::info("job={} SUCCEEDED (attempt {})", job->id.value(), job->attempt);
    return grpc::Status::OK;
  }

  grpc::Status Fail(grpc::ServerContext* ctx, const v1::FailRequest* req,
                    v1::FailResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kWorker});
    if (!who.ok()) return to_grpc(who.status());
    const FailureReport why{req->error().code(), req->error().message(), req->error().retryable()};
    auto state = d_.queue.fail(JobId(req->job_id()), LeaseToken(req->lease_token()), why);
    if (!state.ok()) return to_grpc(state.status());
    response->set_state(state_to_proto(*state));
    spdlog::info("job={} attempt failed ({}: {}) -> {}", req->job_id(), why.code, why.message,
                 state_name(*state));
    return grpc::Status::OK;
  }

 private:
  ServiceDeps d_;
};

}  // namespace

void to_proto(const JobRecord& j, v1::Job* out) {
  out->Clear();
  out->set_job_id(j.id.value());
  out->set_state(state_to_proto(j.state));
  out->set_template_name(j.template_name);
  out->set_settings_json(j.settings_json);
  out->set_scan_size(j.scan_size);
  out->set_scan_sha256(j.scan_digest.value());
  out->set_idempotency_key(j.idempotency_key);
  out->set_attempt(j.attempt);
  out->set_max_attempts(j.max_attempts);
  auto* p = out->mutable_progress();
  p->set_stage(j.stage);
  p->set_fraction(j.fraction);
  p->set_message(j.progress_message);
  p->set_updated_ms(j.progress_ms);
  if (!j.error_code.empty()) {
    auto* e = out->mutable_error();
    e->set_code(j.error_code);
    e->set_message(j.error_message);
    e->set_retryable(j.error_retryable);
  }
  for (const auto& a : j.artifacts) {
    auto* pa = out->add_artifacts();
    pa->set_name(a.name);
    pa->set_size(a.size);
    pa->set_sha256(a.digest.value());
  }
  for (const auto& l : j.levels) {
    auto* pl = out->add_levels();
    pl->set_level(l.level);
    pl->set_name(l.name);
    for (const auto& [k, v] : l.metrics) (*pl->mutable_metrics())[k] = v;
  }
  out->set_created_ms(j.created_ms);
  out->set_updated_ms(j.updated_ms);
  out->set_finished_ms(j.finished_ms);
  out->set_not_before_ms(j.not_before_ms);
}

std::unique_ptr<v1::JobService::Service> make_job_service(ServiceDeps deps) {
  return std::make_unique<JobServiceImpl>(deps);
}

std::unique_ptr<v1::WorkerService::Service> make_worker_service(ServiceDeps deps) {
  return std::make_unique<WorkerServiceImpl>(deps);
}

}  // namespace scanrig::service
