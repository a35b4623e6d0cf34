#pragma once
// Where jobs live. The queue logic (server/job_queue.h) is written against this interface;
// SqliteJobStore is the one-machine implementation and a PostgreSQL one fills it to scale out
// (every method is one transaction: SELECT ... FOR UPDATE + UPDATE there, BEGIN IMMEDIATE here).
//
//   SqliteJobStore store;
//   SCANRIG_RETURN_IF_ERROR(store.open("/var/lib/scanrig/jobs.db"));
//   StatusOr<JobRecord> job = store.update_job(id, [&](JobRecord& j) {
//     if (j.lease_token != token) return absl::FailedPreconditionError("lease lost");
//     j.state = JobState::kSucceeded;
//     return absl::OkStatus();
//   });
//
// Every change of a job's state or attempt is also appended to a transitions log (job, attempt,
// from, to, time, reason) in the same transaction: the invariant checks of the tests read it.
#include <functional>
#include <map>
#include <optional>
#include <vector>

#include "core/status.h"
#include "server/job_record.h"

namespace scanrig::service {

struct InsertOutcome {
  JobRecord job;         ///< the stored job: the new one, or the one holding the key
  bool created = false;  ///< false when (tenant, idempotency_key) already named a job
};

struct ListQuery {
  std::optional<TenantId> tenant;  ///< nullopt: every tenant (operators)
  std::optional<JobState> state;   ///< nullopt: every state
  int64_t before_seq = 0;          ///< only jobs with seq < this (paging); 0 = no bound
  int limit = 100;
};

struct TransitionRecord {
  JobId job;
  int attempt = 0;
  JobState from = JobState::kUnspecified;
  JobState to = JobState::kUnspecified;
  int64_t at_ms = 0;
  std::string reason;
};

/// A page of finished jobs, by keyset: the cursor is the last (finished_ms, seq) seen.
struct FinishedPage {
  int64_t finished_before_ms = 0;
  int64_t after_finished_ms = 0;
  int64_t after_seq = 0;
  int limit = 500;
};

/// How many jobs each state holds, for the metrics endpoint (docs/architecture.md, "Metrics").
struct JobCounts {
  std::map<JobState, int64_t> by_state;  ///< states with no job are absent
  int64_t eligible = 0;                  ///< QUEUED with not_before_ms <= the time asked about
};

using JobMutation = std::function<Status(JobRecord&)>;

class JobStore {
 public:
  virtual ~JobStore() = default;

  /// Inserts `job` (its seq is assigned) unless its tenant already has a job with the same
  /// non-empty idempotency key; then returns that job with created = false.
  virtual StatusOr<InsertOutcome> insert_job(const JobRecord& job) = 0;
  virtual StatusOr<std::optional<JobRecord>> find_job(const JobId& id) = 0;
  virtual StatusOr<std::optional<JobRecord>> find_by_key(const TenantId& tenant,
                                                         const std::string& idempotency_key) = 0;
  /// Newest first.
  virtual StatusOr<std::vector<JobRecord>> list_jobs(const ListQuery& query) = 0;
  /// Reads the job, applies `mutate`, writes it back, atomically. A non-OK status from
  /// `mutate` aborts the transaction and is returned. NotFound if there is no such job.
  virtual StatusOr<JobRecord> update_job(const JobId& id, const JobMutation& mutate) = 0;
  /// Atomically: the oldest QUEUED job with not_before_ms <= now_ms, passed to `mutate`
  /// (which leases it) and written back. nullopt when no job is eligible.
  virtual StatusOr<std::optional<JobRecord>> claim_next(int64_t now_ms,
                                                        const JobMutation& mutate) = 0;
  /// Rescues expired leases: atomically, every RUNNING job whose lease expired before now_ms
  /// (at most `limit`, the longest expired first) is passed to `mutate` (which ends the
  /// attempt) and written back only while it is still that expired attempt: a conditional
  /// update, so that of several front ends sweeping at once each attempt is ended by one, and
  /// a job renewed or rescued meanwhile is left alone. Returns the jobs as written.
  virtual StatusOr<std::vector<JobRecord>> rescue_expired(int64_t now_ms, int limit,
                                                          const JobMutation& mutate) = 0;
  /// The earliest not_before_ms among QUEUED jobs, nullopt if none is queued.
  virtual StatusOr<std::optional<int64_t>> next_eligible_ms() = 0;
  /// Jobs per state, and the QUEUED ones a lease at now_ms could take (one scan of the table).
  virtual StatusOr<JobCounts> job_counts(int64_t now_ms) = 0;

  /// Records an artifact uploaded during `attempt` (replacing one of the same name).
  virtual Status put_attempt_artifact(const JobId& id, int attempt,
                                      const ArtifactRecord& artifact) = 0;
  virtual StatusOr<std::vector<ArtifactRecord>> attempt_artifacts(const JobId& id, int attempt) = 0;
  /// The transitions log of one job, oldest first.
  virtual StatusOr<std::vector<TransitionRecord>> transitions(const JobId& id) = 0;

  /// OK when the store answers (the front end's health: NOT_SERVING while it does not).
  virtual Status ping() = 0;

  // ---- storage (server/retention.h, server/storage_budget.h) ----
  /// Terminal jobs that finished before page.finished_before_ms, ordered by (finished_ms,
  /// seq) from just after the page's cursor, at most page.limit.
  virtual StatusOr<std::vector<JobRecord>> finished_jobs(const FinishedPage& page) = 0;
  /// Deletes a job with its attempts' artifacts and its transitions. NotFound if none.
  virtual Status delete_job(const JobId& id) = 0;
  /// Every blob a stored job keeps (with repeats): the scans of jobs whose files are not
  /// deleted, and the artifacts of their current attempt. What the blob collector spares.
  virtual StatusOr<std::vector<BlobDigest>> referenced_blobs() = 0;
  /// The bytes of the blobs a tenant's jobs keep (a blob two jobs share counts twice): what
  /// the tenant's storage quota is charged.
  virtual StatusOr<int64_t> tenant_bytes(const TenantId& tenant) = 0;
};

}  // namespace scanrig::service
