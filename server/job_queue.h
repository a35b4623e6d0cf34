#pragma once
// The queue's rules over a JobStore, with no network: submission and idempotency, leases with
// fencing tokens, heartbeats, completion exactly once, retries with backoff, attempts,
// cancellation, tenant isolation. The gRPC services (server/services.cpp) are thin adapters.
//
//   SqliteJobStore store;  ...open...
//   SystemClock clock;
//   JobQueue queue(store, clock, QueueSettings{});
//   StatusOr<SubmitOutcome> s = queue.submit(principal, spec, scan_digest);
//   StatusOr<std::optional<Lease>> lease = queue.lease(WorkerId("host:1"), 10'000);
//   queue.heartbeat(lease->job_id, lease->token, progress);   // extends the lease
//   queue.complete(lease->job_id, lease->token, {"report.json"}, levels);
//   // a sweeper thread calls queue.sweep_expired() every sweep_interval_ms
//
// Thread-safe. Watches are woken by every change made through the queue, by
// changed_elsewhere() (another front end's change to a shared store) and by shutdown(). A
// waiting lease is woken only when jobs may have become leasable: one waiter per job queued
// (a submit, a retry, each job a sweep rescued, each one changed_elsewhere() is told of), every
// waiter when the number is not known; so that a job is claimed by one query, not by every
// waiter at once. A waiting lease also re-reads the store every poll_interval_ms.
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/clock.h"
#include "server/job_store.h"

namespace scanrig::service {

enum class Role { kClient, kOperator, kWorker };

/// Who is calling: from the bearer token (Authenticator, server/config.h).
struct Principal {
  TenantId tenant;
  Role role = Role::kClient;
};

/// Whether `who` may see what tenant `owner` owns: its own tenant's, anything for an operator.
/// The one tenant-isolation rule (jobs, upload sessions); what is not visible is NotFound.
bool visible_to(const Principal& who, const TenantId& owner);

struct QueueSettings {
  /// A lease ends this long after the last heartbeat. Longer tolerates slow networks and GC
  /// pauses; shorter re-runs the job of a dead worker sooner.
  int64_t lease_ttl_ms = 60'000;
  /// What workers are told to heartbeat at; well under lease_ttl_ms (a third or less).
  int64_t heartbeat_interval_ms = 10'000;
  /// How often the sweeper looks for expired leases.
  int64_t sweep_interval_ms = 15'000;
  /// Attempts (leases) a job gets before it is FAILED. Protects workers from poison jobs.
  int max_attempts = 3;
  /// Retry backoff: min(retry_base_ms * 2^(attempt-1), retry_cap_ms) times a random factor
  /// in [0.5, 1] (jitter, so jobs that failed together do not retry together).
  int64_t retry_base_ms = 1'000;
  int64_t retry_cap_ms = 60'000;
  /// Upper bound of a Lease long-poll, whatever the worker asks for.
  int64_t max_lease_wait_ms = 30'000;
  /// How often a waiting Lease re-reads the store for jobs it was not told about: those
  /// another front end queued when no notification reaches this one (SQLite has one front
  /// end; on PostgreSQL, server/pg_listener.h wakes it at once and this is the fallback).
  int64_t poll_interval_ms = 1'000;

  Status validate() const;
};

/// What a submit asks for (the upload's header, after the scan is stored).
struct SubmitSpec {
  std::string template_name;
  std::string settings_json;
  std::string landmarks_json;
  BlobDigest scan_digest;
  int64_t scan_size = 0;
  std::string idempotency_key;

  /// SHA-256 over every field but the key: what an idempotent retry must repeat exactly.
  std::string request_digest() const;
};

struct SubmitOutcome {
  JobRecord job;
  bool deduplicated = false;  ///< the key named an existing job; nothing was created
};

struct Lease {
  JobRecord job;  ///< RUNNING, attempt and lease_token set
  int64_t lease_ttl_ms = 0;
  int64_t heartbeat_interval_ms = 0;
};

struct ProgressUpdate {
  std::string stage;
  double fraction = 0;
  std::string message;
};

struct HeartbeatOutcome {
  int64_t lease_expires_ms = 0;
  bool cancelled = false;
};

struct FailureReport {
  std::string code;  ///< absl code name
  std::string message;
  bool retryable = true;
};

/// What this queue (one front end) has done since it started: the metrics endpoint's counters.
/// An expired lease counts once, on the front end whose sweep ended it (the rescue is a
/// conditional update: the others find nothing left to end).
struct QueueCounters {
  uint64_t submitted = 0;       ///< jobs created (an idempotent repeat is not one)
  uint64_t deduplicated = 0;    ///< submits answered with the job their key names
  uint64_t leases = 0;          ///< attempts started
  uint64_t succeeded = 0;       ///< attempts completed
  uint64_t failed_retried = 0;  ///< attempts failed or expired, the job queued again
  uint64_t failed_final = 0;    ///< attempts failed or expired, the job FAILED
  uint64_t lease_expiries = 0;  ///< expired leases this queue's sweeps ended
  uint64_t lease_rescues = 0;   ///< ... of which the job was queued for another attempt
  uint64_t cancelled = 0;       ///< jobs cancelled
};

struct CancelOutcome {
  JobRecord job;
  bool was_terminal = false;
};

class JobQueue {
 public:
  JobQueue(JobStore& store, const Clock& clock, QueueSettings settings);

  const QueueSettings& settings() const { return settings_; }

  // ---- public API (tenant-scoped: another tenant's job is NotFound, like a missing one) ----
  /// The job holding `key` for this tenant: nullopt if none; AlreadyExists if it was made
  /// from a different payload. Lets the front end skip an upload on an idempotent retry.
  StatusOr<std::optional<JobRecord>> find_idempotent(const Principal& who, const SubmitSpec& spec);
  /// Queues a job for a stored scan (idempotent on spec.idempotency_key).
  StatusOr<SubmitOutcome> submit(const Principal& who, const SubmitSpec& spec);
  StatusOr<JobRecord> get(const Principal& who, const JobId& id);
  /// A page, newest first; `page_token` is the opaque token of the previous page.
  StatusOr<std::vector<JobRecord>> list(const Principal& who, std::optional<JobState> state,
                                        int page_size, const std::string& page_token,
                                        std::string* next_page_token);
  StatusOr<CancelOutcome> cancel(const Principal& who, const JobId& id);
  /// One artifact of a SUCCEEDED job whose files are still kept: FailedPrecondition before
  /// it SUCCEEDED, NotFound for a name it lacks or files the retention policy deleted.
  StatusOr<ArtifactRecord> artifact(const Principal& who, const JobId& id, const std::string& name);

  // ---- worker API (fenced by the lease token) ----
  /// Leases the oldest eligible job, waiting up to `wait_ms` (capped) for one; nullopt if
  /// none came or shutdown() was called.
  StatusOr<std::optional<Lease>> lease(const WorkerId& worker, int64_t wait_ms);
  StatusOr<HeartbeatOutcome> heartbeat(const JobId& id, const LeaseToken& token,
                                       const ProgressUpdate& progress);
  /// OK when `token` is the current lease of the RUNNING job; FailedPrecondition otherwise.
  StatusOr<JobRecord> check_lease(const JobId& id, const LeaseToken& token);
  /// Records an uploaded artifact of the current attempt.
  Status add_artifact(const JobId& id, const LeaseToken& token, const ArtifactRecord& artifact);
  /// The job becomes SUCCEEDED with the named artifacts of this attempt. Repeating it with the
  /// same token after it was accepted returns the job unchanged; `accepted_now`, when given,
  /// tells the first acceptance (true) from such a repeat (false).
  StatusOr<JobRecord> complete(const JobId& id, const LeaseToken& token,
                               const std::vector<std::string>& artifact_names,
                               const std::vector<LevelRecord>& levels,
                               bool* accepted_now = nullptr);
  /// Ends the attempt: QUEUED again after a backoff if retryable and attempts remain, else
  /// FAILED. Returns the new state.
  StatusOr<JobState> fail(const JobId& id, const LeaseToken& token, const FailureReport& why);

  // ---- maintenance ----
  /// Ends every expired lease as a retryable failure. Returns how many.
  StatusOr<int> sweep_expired();
  /// A snapshot of the counters.
  QueueCounters counters() const;
  /// A counter that increases with every change made through this queue.
  uint64_t version() const;
  /// Waits until version() != seen, the deadline (ms, clock-independent steady wait of at
  /// most `max_wait_ms`) passes, or shutdown. Returns the current version.
  uint64_t wait_for_change(uint64_t seen, int64_t max_wait_ms);
  /// Wakes the waiters for a change made outside this queue (another front end's, announced
  /// by the shared store): `jobs_queued` waiting leases look for a job again at once; every
  /// one when 0 (not known how many, as after a lost connection to the store).
  void changed_elsewhere(int jobs_queued = 0) {
    notify();
    offer(jobs_queued);
  }
  /// Wakes every waiter; lease() returns nullopt from then on.
  void shutdown();
  bool shutting_down() const;

 private:
  void notify();
  /// `jobs` jobs may have become leasable: wakes as many waiting leases; 0: every one.
  void offer(int jobs);
  /// Waits until offer() was called after the caller read `seen` (offers()), shutdown, or
  /// `max_wait_ms`.
  void wait_for_offer(uint64_t seen, int64_t max_wait_ms);
  uint64_t offers() const;
  /// Adds 1 to a counter (under the queue's mutex).
  void count(uint64_t QueueCounters::*counter);
  /// Counts the end of an attempt by the state it left the job in.
  void count_attempt_end(JobState state);
  int64_t backoff_ms(int attempt_just_failed);
  Status ensure_visible(const Principal& who, const JobRecord& job) const;

  JobStore& store_;
  const Clock& clock_;
  QueueSettings settings_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  uint64_t version_ = 0;
  std::condition_variable offered_;  // waiting leases, woken one at a time
  uint64_t offers_ = 0;
  int lease_waiters_ = 0;
  bool shutdown_ = false;
  QueueCounters counters_;  // under mutex_
};

}  // namespace scanrig::service
