#include "server/job_queue.h"

#include "proto/contract/job_contract.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "proto/contract/sha256.h"

namespace scanrig::service {
namespace {

Status lease_lost(const JobId& id, const std::string& why) {
  return absl::FailedPreconditionError("lease lost: job " + id.value() + " " + why);
}

// The lease `token` is the current one of a RUNNING job whose lease has not expired.
Status check_current(const JobRecord& job, const LeaseToken& token, int64_t now_ms) {
  if (token.empty() || job.lease_token != token) {
    return lease_lost(job.id, "is leased under another token (a newer attempt, or none)");
  }
  if (job.state != JobState::kRunning) {
    return lease_lost(job.id, "is " + std::string(state_name(job.state)));
  }
  if (job.lease_expires_ms < now_ms) {
    return lease_lost(job.id,
                      "lease expired " + std::to_string(now_ms - job.lease_expires_ms) + " ms ago");
  }
  return absl::OkStatus();
}

std::string clip(const std::string& s, size_t n) { return s.size() <= n ? s : s.substr(0, n); }

}  // namespace

Status QueueSettings::validate() const {
  if (lease_ttl_ms <= 0) return absl::InvalidArgumentError("lease_ttl_ms must be positive");
  if (heartbeat_interval_ms <= 0 || heartbeat_interval_ms >= lease_ttl_ms) {
    return absl::InvalidArgumentError("heartbeat_interval_ms must be in (0, lease_ttl_ms)");
  }
  if (sweep_interval_ms <= 0) return absl::InvalidArgumentError("sweep_interval_ms must be > 0");
  if (max_attempts < 1) return absl::InvalidArgumentError("max_attempts must be at least 1");
  if (retry_base_ms < 0 || retry_cap_ms < retry_base_ms) {
    return absl::InvalidArgumentError("need 0 <= retry_base_ms <= retry_cap_ms");
  }
  if (max_lease_wait_ms < 0) return absl::InvalidArgumentError("max_lease_wait_ms must be >= 0");
  if (poll_interval_ms <= 0) return absl::InvalidArgumentError("poll_interval_ms must be > 0");
  return absl::OkStatus();
}

std::string SubmitSpec::request_digest() const {
  Sha256 h;
  // Length-prefixed, so ("ab","c") and ("a","bc") differ.
  for (const std::string* field : {&template_name, &settings_json, &landmarks_json}) {
    h.update(std::to_string(field->size()) + ":");
    h.update(*field);
  }
  h.update(scan_digest.value() + ":" + std::to_string(scan_size));
  return h.finish().value();
}

JobQueue::JobQueue(JobStore& store, const Clock& clock, QueueSettings settings)
    : store_(store), clock_(clock), settings_(settings) {}

bool visible_to(const Principal& who, const TenantId& owner) {
  return who.role == Role::kOperator || owner == who.tenant;
}

Status JobQueue::ensure_visible(const Principal& who, const JobRecord& job) const {
  if (visible_to(who, job.tenant)) return absl::OkStatus();
  // Exactly the answer for a missing job: nothing tells the caller the id exists.
  return absl::NotFoundError("job " + job.id.value() + " not found");
}

StatusOr<std::optional<JobRecord>> JobQueue::find_idempotent(const Principal& who,
                                                             const SubmitSpec& spec) {
  if (spec.idempotency_key.empty()) return std::optional<JobRecord>();
  SCANRIG_ASSIGN_OR_RETURN(auto job, store_.find_by_key(who.tenant, spec.idempotency_key));
  if (!job) return std::optional<JobRecord>();
  if (job->request_digest != spec.request_digest()) {
    return absl::AlreadyExistsError("idempotency key '" + spec.idempotency_key +
                                    "' was already used for a different request (job " +
                                    job->id.value() + ")");
  }
  return job;
}

StatusOr<SubmitOutcome> JobQueue::submit(const Principal& who, const SubmitSpec& spec) {
  const int64_t now = clock_.now_ms();
  JobRecord job;
  job.id = JobId::generate();
  job.tenant = who.tenant;
  job.idempotency_key = spec.idempotency_key;
  job.request_digest = spec.request_digest();
  job.state = JobState::kQueued;
  job.template_name = spec.template_name;
  job.settings_json = spec.settings_json;
  job.landmarks_json = spec.landmarks_json;
  job.scan_digest = spec.scan_digest;
  job.scan_size = spec.scan_size;
  job.max_attempts = settings_.max_attempts;
  job.created_ms = job.updated_ms = now;
  SCANRIG_ASSIGN_OR_RETURN(InsertOutcome made, store_.insert_job(job));
  if (!made.created && made.job.request_digest != job.request_digest) {
    return absl::AlreadyExistsError("idempotency key '" + spec.idempotency_key +
                                    "' was already used for a different request (job " +
                                    made.job.id.value() + ")");
  }
  count(made.created ? &QueueCounters::submitted : &QueueCounters::deduplicated);
  if (made.created) {
    notify();
    offer(1);
  }
  return SubmitOutcome{std::move(made.job), !made.created};
}

StatusOr<JobRecord> JobQueue::get(const Principal& who, const JobId& id) {
  SCANRIG_ASSIGN_OR_RETURN(auto job, store_.find_job(id));
  if (!job) return absl::NotFoundError("job " + id.value() + " not found");
  SCANRIG_RETURN_IF_ERROR(ensure_visible(who, *job));
  return std::move(*job);
}

StatusOr<ArtifactRecord> JobQueue::artifact(const Principal& who, const JobId& id,
                                            const std::string& name) {
  SCANRIG_ASSIGN_OR_RETURN(JobRecord job, get(who, id));
  if (job.state != JobState::kSucceeded) {
    return absl::FailedPreconditionError("job " + job.id.value() + " is " +
                                         std::string(state_name(job.state)) +
                                         "; artifacts exist only once it SUCCEEDED");
  }
  if (job.files_deleted_ms > 0) {
    return absl::NotFoundError("job " + job.id.value() +
                               "'s scan and artifacts were deleted (the retention policy or an "
                               "operator's request)");
  }
  auto it = std::find_if(job.artifacts.begin(), job.artifacts.end(),
                         [&](const ArtifactRecord& a) { return a.name == name; });
  if (it == job.artifacts.end()) {
    return absl::NotFoundError("job " + job.id.value() + " has no artifact '" +
                               name.substr(0, 128) + "'");
  }
  return *it;
}

StatusOr<std::vector<JobRecord>> JobQueue::list(const Principal& who, std::optional<JobState> state,
                                                int page_size, const std::string& page_token,
                                                std::string* next_page_token) {
  if (page_size < 0 || page_size > 1000) {
    return absl::InvalidArgumentError("page_size must be in 0..1000");
  }
  ListQuery q;
  if (who.role != Role::kOperator) q.tenant = who.tenant;
  q.state = state;
  q.limit = page_size == 0 ? 100 : page_size;
  if (!page_token.empty()) {
    try {
      size_t used = 0;
      q.before_seq = std::stoll(page_token, &used);
      if (used != page_token.size() || q.before_seq <= 0) throw std::invalid_argument("token");
    } catch (const std::exception&) {
      return absl::InvalidArgumentError("page_token '" + clip(page_token, 40) +
                                        "' is not one this server returned");
    }
  }
  SCANRIG_ASSIGN_OR_RETURN(auto jobs, store_.list_jobs(q));
  if (next_page_token) {
    *next_page_token = static_cast<int>(jobs.size()) == q.limit && !jobs.empty()
                           ? std::to_string(jobs.back().seq)
                           : std::string();
  }
  return jobs;
}

StatusOr<CancelOutcome> JobQueue::cancel(const Principal& who, const JobId& id) {
  bool was_terminal = false;
  const int64_t now = clock_.now_ms();
  auto job = store_.update_job(id, [&](JobRecord& j) -> Status {
    SCANRIG_RETURN_IF_ERROR(ensure_visible(who, j));
    if (is_terminal(j.state)) {
      was_terminal = true;
      return absl::OkStatus();
    }
    j.state = JobState::kCancelled;
    j.error_code = "CANCELLED";
    j.error_message = "cancelled at the request of tenant " + who.tenant.value();
    j.error_retryable = false;
    j.finished_ms = j.updated_ms = now;
    return absl::OkStatus();
  });
  if (!job.ok()) {
    if (job.status().code() == absl::StatusCode::kNotFound) {
      return absl::NotFoundError("job " + id.value() + " not found");
    }
    return job.status();
  }
  if (!was_terminal) {
    count(&QueueCounters::cancelled);
    notify();
  }
  return CancelOutcome{std::move(*job), was_terminal};
}

StatusOr<std::optional<Lease>> JobQueue::lease(const WorkerId& worker, int64_t wait_ms) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(std::clamp<int64_t>(wait_ms, 0, settings_.max_lease_wait_ms));
  while (true) {
    if (shutting_down()) return std::optional<Lease>();
    const uint64_t seen = offers();
    const int64_t now = clock_.now_ms();
    SCANRIG_ASSIGN_OR_RETURN(auto claimed, store_.claim_next(now, [&](JobRecord& j) {
      j.state = JobState::kRunning;
      j.attempt += 1;
      j.lease_token = LeaseToken::generate();
      j.lease_worker = worker;
      j.lease_expires_ms = now + settings_.lease_ttl_ms;
      j.not_before_ms = 0;
      j.stage.clear();
      j.fraction = 0;
      j.progress_message.clear();
      j.progress_ms = now;
      j.updated_ms = now;
      return absl::OkStatus();
    }));
    if (claimed) {
      count(&QueueCounters::leases);
      notify();
      return std::optional<Lease>(
          Lease{std::move(*claimed), settings_.lease_ttl_ms, settings_.heartbeat_interval_ms});
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) return std::optional<Lease>();
    int64_t wait = std::min<int64_t>(left, settings_.poll_interval_ms);
    SCANRIG_ASSIGN_OR_RETURN(auto next, store_.next_eligible_ms());
    if (next && *next > now) wait = std::min<int64_t>(wait, *next - now + 1);
    wait_for_offer(seen, wait);
  }
}

StatusOr<HeartbeatOutcome> JobQueue::heartbeat(const JobId& id, const LeaseToken& token,
                                               const ProgressUpdate& progress) {
  const int64_t now = clock_.now_ms();
  HeartbeatOutcome outcome;
  auto job = store_.update_job(id, [&](JobRecord& j) -> Status {
    if (j.state == JobState::kCancelled && !token.empty() && j.lease_token == token) {
      outcome.cancelled = true;
      return absl::OkStatus();
    }
    SCANRIG_RETURN_IF_ERROR(check_current(j, token, now));
    j.lease_expires_ms = now + settings_.lease_ttl_ms;
    j.stage = clip(progress.stage, 64);
    j.fraction = std::isfinite(progress.fraction) ? std::clamp(progress.fraction, 0.0, 1.0) : 0.0;
    j.progress_message = clip(progress.message, 512);
    j.progress_ms = j.updated_ms = now;
    outcome.lease_expires_ms = j.lease_expires_ms;
    return absl::OkStatus();
  });
  if (!job.ok()) {
    if (job.status().code() == absl::StatusCode::kNotFound) {
      return lease_lost(id, "does not exist");
    }
    return job.status();
  }
  if (!outcome.cancelled) notify();
  return outcome;
}

StatusOr<JobRecord> JobQueue::check_lease(const JobId& id, const LeaseToken& token) {
  SCANRIG_ASSIGN_OR_RETURN(auto job, store_.find_job(id));
  if (!job) return lease_lost(id, "does not exist");
  SCANRIG_RETURN_IF_ERROR(check_current(*job, token, clock_.now_ms()));
  return std::move(*job);
}

Status JobQueue::add_artifact(const JobId& id, const LeaseToken& token,
                              const ArtifactRecord& artifact) {
  SCANRIG_ASSIGN_OR_RETURN(const JobRecord job, check_lease(id, token));
  return store_.put_attempt_artifact(id, job.attempt, artifact);
}

StatusOr<JobRecord> JobQueue::complete(const JobId& id, const LeaseToken& token,
                                       const std::vector<std::string>& artifact_names,
                                       const std::vector<LevelRecord>& levels, bool* accepted_now) {
  if (accepted_now != nullptr) *accepted_now = false;
  SCANRIG_ASSIGN_OR_RETURN(auto current, store_.find_job(id));
  if (!current) return lease_lost(id, "does not exist");
  if (current->state == JobState::kSucceeded && !token.empty() && current->lease_token == token) {
    return std::move(*current);  // a repeated Complete of the accepted attempt
  }
  SCANRIG_RETURN_IF_ERROR(check_current(*current, token, clock_.now_ms()));
  const int attempt = current->attempt;
  std::vector<ArtifactRecord> uploaded;
  if (!artifact_names.empty()) {  // else nothing to look up: one store call fewer
    SCANRIG_ASSIGN_OR_RETURN(uploaded, store_.attempt_artifacts(id, attempt));
  }
  std::vector<ArtifactRecord> results;
  for (const std::string& name : artifact_names) {
    auto it = std::find_if(uploaded.begin(), uploaded.end(),
                           [&](const ArtifactRecord& a) { return a.name == name; });
    if (it == uploaded.end()) {
      return absl::FailedPreconditionError("artifact '" + clip(name, 100) +
                                           "' was not uploaded in attempt " +
                                           std::to_string(attempt));
    }
    results.push_back(*it);
  }
  const int64_t now = clock_.now_ms();
  SCANRIG_ASSIGN_OR_RETURN(auto done, store_.update_job(id, [&](JobRecord& j) -> Status {
    SCANRIG_RETURN_IF_ERROR(check_current(j, token, now));
    if (j.attempt != attempt) return lease_lost(id, "moved to another attempt");
    j.state = JobState::kSucceeded;
    j.artifacts = results;
    j.levels = levels;
    j.error_code.clear();
    j.error_message.clear();
    j.error_retryable = false;
    j.stage = "done";
    j.fraction = 1;
    j.progress_ms = j.updated_ms = j.finished_ms = now;
    return absl::OkStatus();
  }));
  count(&QueueCounters::succeeded);
  if (accepted_now != nullptr) *accepted_now = true;
  notify();
  return done;
}

int64_t JobQueue::backoff_ms(int attempt_just_failed) {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  const int shift = std::clamp(attempt_just_failed - 1, 0, 30);
  const double full = std::min<double>(
      static_cast<double>(settings_.retry_base_ms) * static_cast<double>(int64_t{1} << shift),
      static_cast<double>(settings_.retry_cap_ms));
  std::uniform_real_distribution<double> jitter(0.5, 1.0);
  return static_cast<int64_t>(full * jitter(rng));
}

namespace {

// An attempt ended without success: retry after `delay` or give up. Shared by Fail and the
// lease sweeper.
void end_attempt(JobRecord& j, const FailureReport& why, bool retryable, int64_t now,
                 int64_t delay) {
  j.error_code = why.code.empty() ? "UNKNOWN" : clip(why.code, 40);
  j.error_retryable = retryable;
  j.lease_token = LeaseToken();  // every later call with the old token is stale
  j.lease_expires_ms = 0;
  j.updated_ms = now;
  if (retryable && j.attempt < j.max_attempts) {
    j.state = JobState::kQueued;
    j.not_before_ms = now + delay;
    j.error_message =
        "attempt " + std::to_string(j.attempt) + " failed: " + clip(why.message, 2000);
    return;
  }
  j.state = JobState::kFailed;
  j.finished_ms = now;
  j.error_message = retryable ? "gave up after " + std::to_string(j.attempt) + " of " +
                                    std::to_string(j.max_attempts) +
                                    " attempts; last: " + clip(why.message, 2000)
                              : clip(why.message, 2000);
}

}  // namespace

StatusOr<JobState> JobQueue::fail(const JobId& id, const LeaseToken& token,
                                  const FailureReport& why) {
  const int64_t now = clock_.now_ms();
  const bool retryable = why.retryable && is_retryable_code(why.code);
  SCANRIG_ASSIGN_OR_RETURN(auto job, store_.update_job(id, [&](JobRecord& j) -> Status {
    SCANRIG_RETURN_IF_ERROR(check_current(j, token, now));
    end_attempt(j, why, retryable, now, backoff_ms(j.attempt));
    return absl::OkStatus();
  }));
  count_attempt_end(job.state);
  notify();
  if (job.state == JobState::kQueued) offer(1);
  return job.state;
}

StatusOr<int> JobQueue::sweep_expired() {
  const int64_t now = clock_.now_ms();
  // One conditional update per expired attempt (JobStore::rescue_expired): front ends
  // sweeping the same store at once end each attempt once.
  SCANRIG_ASSIGN_OR_RETURN(auto rescued, store_.rescue_expired(now, 1000, [&](JobRecord& j) {
    const FailureReport why{"ABORTED",
                            "lease expired: worker '" + j.lease_worker.value() +
                                "' stopped heartbeating during attempt " +
                                std::to_string(j.attempt),
                            true};
    end_attempt(j, why, true, now, backoff_ms(j.attempt));
    return absl::OkStatus();
  }));
  for (const JobRecord& j : rescued) {
    count(&QueueCounters::lease_expiries);
    if (j.state == JobState::kQueued) count(&QueueCounters::lease_rescues);
    count_attempt_end(j.state);
  }
  if (!rescued.empty()) {
    notify();
    offer(static_cast<int>(rescued.size()));
  }
  return static_cast<int>(rescued.size());
}

QueueCounters JobQueue::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

void JobQueue::count(uint64_t QueueCounters::*counter) {
  std::lock_guard lock(mutex_);
  ++(counters_.*counter);
}

void JobQueue::count_attempt_end(JobState state) {
  count(state == JobState::kQueued ? &QueueCounters::failed_retried : &QueueCounters::failed_final);
}

uint64_t JobQueue::version() const {
  std::lock_guard lock(mutex_);
  return version_;
}

uint64_t JobQueue::wait_for_change(uint64_t seen, int64_t max_wait_ms) {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, std::chrono::milliseconds(std::max<int64_t>(max_wait_ms, 0)),
                    [&] { return version_ != seen || shutdown_; });
  return version_;
}

void JobQueue::notify() {
  {
    std::lock_guard lock(mutex_);
    ++version_;
  }
  changed_.notify_all();
}

void JobQueue::offer(int jobs) {
  int waiting = 0;
  {
    std::lock_guard lock(mutex_);
    ++offers_;
    waiting = lease_waiters_;
  }
  if (jobs <= 0 || jobs >= waiting) {
    offered_.notify_all();
    return;
  }
  for (int i = 0; i < jobs; ++i) offered_.notify_one();
}

uint64_t JobQueue::offers() const {
  std::lock_guard lock(mutex_);
  return offers_;
}

void JobQueue::wait_for_offer(uint64_t seen, int64_t max_wait_ms) {
  std::unique_lock lock(mutex_);
  ++lease_waiters_;
  offered_.wait_for(lock, std::chrono::milliseconds(std::max<int64_t>(max_wait_ms, 0)),
                    [&] { return offers_ != seen || shutdown_; });
  --lease_waiters_;
}

void JobQueue::shutdown() {
  {
    std::lock_guard lock(mutex_);
    shutdown_ = true;
  }
  changed_.notify_all();
  offered_.notify_all();
}

bool JobQueue::shutting_down() const {
  std::lock_guard lock(mutex_);
  return shutdown_;
}

}  // namespace scanrig::service
