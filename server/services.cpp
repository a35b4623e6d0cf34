#include "server/services.h"

#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

#include "proto/contract/level_report_proto.h"
#include "server/job_streams.h"
#include "server/submit_header.h"

namespace scanrig::service {
namespace {

namespace v1 = scanrig::v1;

JobState state_from_proto(v1::JobState s) { return static_cast<JobState>(static_cast<int>(s)); }

v1::JobState state_to_proto(JobState s) { return static_cast<v1::JobState>(static_cast<int>(s)); }

bool valid_artifact_name(const std::string& name) {
  if (name.empty() || name.size() > 128 || name == "." || name == "..") return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

// The streams are callback reactors (server/job_streams.h): they hold no thread while they wait.
using JobServiceBase =
    v1::JobService::WithCallbackMethod_SubmitJob<v1::JobService::WithCallbackMethod_WatchJob<
        v1::JobService::WithCallbackMethod_GetArtifact<v1::JobService::Service>>>;

class JobServiceImpl final : public JobServiceBase {
 public:
  explicit JobServiceImpl(ServiceDeps deps) : d_(deps) {}

  grpc::ServerReadReactor<v1::SubmitJobRequest>* SubmitJob(
      grpc::CallbackServerContext* ctx, v1::SubmitJobResponse* response) override {
    return start_submit(d_, ctx, response);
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

  grpc::ServerWriteReactor<v1::Job>* WatchJob(grpc::CallbackServerContext* ctx,
                                              const v1::WatchJobRequest* req) override {
    return start_watch(d_, ctx, req);
  }

  grpc::Status ListJobs(grpc::ServerContext* ctx, const v1::ListJobsRequest* req,
                        v1::ListJobsResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    std::optional<JobState> state;
    if (req->state() != v1::JOB_STATE_UNSPECIFIED) state = state_from_proto(req->state());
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

  grpc::ServerWriteReactor<v1::GetArtifactResponse>* GetArtifact(
      grpc::CallbackServerContext* ctx, const v1::GetArtifactRequest* req) override {
    return start_download(d_, ctx, req);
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

  grpc::Status EraseTenantFiles(grpc::ServerContext* ctx, const v1::EraseTenantFilesRequest* req,
                                v1::EraseTenantFilesResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    if (req->tenant().empty()) return {grpc::StatusCode::INVALID_ARGUMENT, "tenant is empty"};
    auto erased = erase_tenant_files(d_.store, d_.blobs, d_.config.retention,
                                     TenantId(req->tenant()), d_.clock.now_ms());
    if (!erased.ok()) return to_grpc(erased.status());
    spdlog::info(
        "operator {} erased the files of tenant {}: {} finished job(s), {} blob(s) ({} bytes) "
        "deleted, {} job(s) not finished left",
        who->tenant.value(), req->tenant(), erased->jobs_files_deleted, erased->blobs.deleted,
        erased->blobs.bytes_freed, erased->jobs_live);
    response->set_jobs_erased(erased->jobs_files_deleted);
    response->set_jobs_live(erased->jobs_live);
    response->set_blobs_deleted(erased->blobs.deleted);
    response->set_bytes_freed(erased->blobs.bytes_freed);
    response->set_blobs_spared_recent(erased->blobs.spared_recent);
    return grpc::Status::OK;
  }

  // ---- resumable uploads: thin over UploadSessions, shared with the HTTP gateway ----

  grpc::Status CreateUpload(grpc::ServerContext* ctx, const v1::CreateUploadRequest* req,
                            v1::CreateUploadResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    if (d_.draining.load()) return {grpc::StatusCode::UNAVAILABLE, "front end is draining"};
    auto made = d_.upload_sessions.create(*who, submit_spec_from_header(req->header()));
    if (!made.ok()) return to_grpc(made.status());
    if (made->upload) to_proto(*made->upload, response->mutable_upload());
    if (made->existing_job) to_proto(*made->existing_job, response->mutable_job());
    return grpc::Status::OK;
  }

  grpc::Status GetUpload(grpc::ServerContext* ctx, const v1::GetUploadRequest* req,
                         v1::Upload* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    auto info = d_.upload_sessions.get(*who, UploadId(req->upload_id()));
    if (!info.ok()) return to_grpc(info.status());
    to_proto(*info, response);
    return grpc::Status::OK;
  }

  grpc::Status AppendUpload(grpc::ServerContext* ctx, const v1::AppendUploadRequest* req,
                            v1::Upload* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    if (static_cast<int64_t>(req->chunk().size()) > d_.config.limits.max_chunk_bytes) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "a chunk of " + std::to_string(req->chunk().size()) + " bytes exceeds " +
                  std::to_string(d_.config.limits.max_chunk_bytes) + " bytes"};
    }
    const UploadId id(req->upload_id());
    {
      auto appender = d_.upload_sessions.begin_append(*who, id, req->offset());
      if (!appender.ok()) return to_grpc(appender.status());
      if (Status s = appender->append(req->chunk()); !s.ok()) return to_grpc(s);
    }
    auto info = d_.upload_sessions.get(*who, id);
    if (!info.ok()) return to_grpc(info.status());
    to_proto(*info, response);
    return grpc::Status::OK;
  }

  grpc::Status FinishUpload(grpc::ServerContext* ctx, const v1::FinishUploadRequest* req,
                            v1::SubmitJobResponse* response) override {
    auto who = authorize(ctx, d_.auth, {Role::kClient, Role::kOperator});
    if (!who.ok()) return to_grpc(who.status());
    auto made = d_.upload_sessions.finish(*who, UploadId(req->upload_id()));
    if (!made.ok()) return to_grpc(made.status());
    to_proto(made->job, response->mutable_job());
    response->set_deduplicated(made->deduplicated);
    return grpc::Status::OK;
  }

 private:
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
    auto lease = d_.queue.check_lease(id, token);
    if (!lease.ok()) return to_grpc(lease.status());
    auto hold = d_.storage.reserve(lease->tenant, declared.size());
    if (!hold.ok()) return to_grpc(hold.status());
    auto writer = d_.blobs.begin_write(declared.size());
    if (!writer.ok()) return to_grpc(writer.status());
    // A sync stream cannot be finished from another thread: the cut cancels it, and the
    // pending Read returns false.
    const int64_t idle_ms = d_.config.limits.upload_idle_timeout_ms;
    IdleCutter::Watch idle =
        d_.cutter.watch(std::chrono::milliseconds(idle_ms), [ctx] { ctx->TryCancel(); });
    while (reader->Read(&msg)) {
      idle.touch();
      if (msg.chunk().size() > kChunkBytes) {
        return {grpc::StatusCode::INVALID_ARGUMENT, "a chunk exceeds 1 MiB"};
      }
      d_.metrics.upload_bytes.add({"artifact"}, static_cast<double>(msg.chunk().size()));
      if (Status s = (*writer)->append(msg.chunk()); !s.ok()) return to_grpc(s);
    }
    if (idle.fired()) {
      return {grpc::StatusCode::DEADLINE_EXCEEDED,
              "the artifact upload sent nothing for " + std::to_string(idle_ms) +
                  " ms (upload_idle_timeout_ms); nothing was stored"};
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
    for (const auto& l : req->levels()) levels.push_back(from_proto(l));
    bool accepted_now = false;
    auto job = d_.queue.complete(JobId(req->job_id()), LeaseToken(req->lease_token()), names,
                                 levels, &accepted_now);
    if (!job.ok()) {
      spdlog::warn("job={} Complete rejected: {}", req->job_id(),
                   std::string(job.status().message()));
      return to_grpc(job.status());
    }
    to_proto(*job, response->mutable_job());
    if (accepted_now) {  // a repeated Complete must not count the attempt's stages twice
      std::vector<std::pair<std::string, double>> stages;
      for (const auto& s : req->stage_durations()) stages.emplace_back(s.stage(), s.seconds());
      d_.metrics.observe_stages(stages);
    }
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

grpc::Status to_grpc(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

StatusOr<Principal> authorize(const grpc::ServerContextBase* ctx, const Authenticator& auth,
                              std::initializer_list<Role> allowed) {
  const auto& md = ctx->client_metadata();
  auto it = md.find("authorization");
  const std::string value =
      it == md.end() ? std::string() : std::string(it->second.data(), it->second.size());
  return authorize(value, auth, allowed);
}

StatusOr<Principal> authorize(std::string_view authorization, const Authenticator& auth,
                              std::initializer_list<Role> allowed) {
  SCANRIG_ASSIGN_OR_RETURN(Principal who, auth.authenticate(authorization));
  if (std::find(allowed.begin(), allowed.end(), who.role) == allowed.end()) {
    return absl::PermissionDeniedError("a " + std::string(role_name(who.role)) +
                                       " token may not call this method");
  }
  return who;
}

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
  for (const auto& l : j.levels) to_proto(l, out->add_levels());
  out->set_created_ms(j.created_ms);
  out->set_updated_ms(j.updated_ms);
  out->set_finished_ms(j.finished_ms);
  out->set_not_before_ms(j.not_before_ms);
}

void to_proto(const UploadInfo& u, v1::Upload* out) {
  out->Clear();
  out->set_upload_id(u.id.value());
  out->set_size(u.size);
  out->set_committed_bytes(u.committed_bytes);
  out->set_scan_sha256(u.scan_digest.value());
  out->set_expires_ms(u.expires_ms);
}

std::unique_ptr<v1::JobService::Service> make_job_service(ServiceDeps deps) {
  return std::make_unique<JobServiceImpl>(deps);
}

std::unique_ptr<v1::WorkerService::Service> make_worker_service(ServiceDeps deps) {
  return std::make_unique<WorkerServiceImpl>(deps);
}

}  // namespace scanrig::service
