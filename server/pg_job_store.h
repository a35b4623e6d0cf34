#pragma once
// The job store on PostgreSQL, for several front ends sharing one queue: any number of front
// ends open it at once, each with a pool of connections, so that one front end's calls run
// side by side and their commits share the server's WAL flushes. Every method is one
// transaction on one connection.
//
//   PgJobStore store;
//   SCANRIG_RETURN_IF_ERROR(store.open("host=db.internal dbname=scanrig user=scanrig"));
//   StatusOr<std::optional<JobRecord>> next = store.claim_next(now_ms, lease_it);
//
// - Leasing: `SELECT ... FOR UPDATE SKIP LOCKED` over a partial index of the queued jobs, so
//   front ends claiming at once take different jobs and never wait on each other.
// - Every read-modify-write (update_job, claim_next) locks its row (FOR UPDATE) for the
//   transaction: the JobQueue's checks of the lease token inside the mutation are fenced.
// - Idempotency keys are unique per tenant in the database (a partial unique index), so two
//   front ends given the same key at once make one job.
// - The schema is versioned and migrated forward at open under a transaction-scoped advisory
//   lock: two front ends starting together apply each step once.
// - A lost connection is re-established on the next call; a call that cannot reach the server
//   is UNAVAILABLE (never a wrong answer), and the transaction it was in is rolled back.
#include <memory>
#include <string>

#include "server/job_store.h"

namespace scanrig::service {

class PgJobStore final : public JobStore {
 public:
  PgJobStore();
  ~PgJobStore() override;
  PgJobStore(const PgJobStore&) = delete;
  PgJobStore& operator=(const PgJobStore&) = delete;

  /// Connects with a libpq connection string ("" reads PGHOST, PGPORT, ... from the
  /// environment), at most `connections` at once (opened as needed), and migrates the schema.
  Status open(const std::string& conninfo, int connections = 8);

  StatusOr<InsertOutcome> insert_job(const JobRecord& job) override;
  StatusOr<std::optional<JobRecord>> find_job(const JobId& id) override;
  StatusOr<std::optional<JobRecord>> find_by_key(const TenantId& tenant,
                                                 const std::string& idempotency_key) override;
  StatusOr<std::vector<JobRecord>> list_jobs(const ListQuery& query) override;
  StatusOr<JobRecord> update_job(const JobId& id, const JobMutation& mutate) override;
  StatusOr<std::optional<JobRecord>> claim_next(int64_t now_ms, const JobMutation& mutate) override;
  StatusOr<std::vector<JobRecord>> rescue_expired(int64_t now_ms, int limit,
                                                  const JobMutation& mutate) override;
  StatusOr<std::optional<int64_t>> next_eligible_ms() override;
  StatusOr<JobCounts> job_counts(int64_t now_ms) override;
  Status put_attempt_artifact(const JobId& id, int attempt,
                              const ArtifactRecord& artifact) override;
  StatusOr<std::vector<ArtifactRecord>> attempt_artifacts(const JobId& id, int attempt) override;
  StatusOr<std::vector<TransitionRecord>> transitions(const JobId& id) override;
  StatusOr<std::vector<JobRecord>> finished_jobs(const FinishedPage& page) override;
  Status delete_job(const JobId& id) override;
  StatusOr<std::vector<BlobDigest>> referenced_blobs() override;
  StatusOr<int64_t> tenant_bytes(const TenantId& tenant) override;
  Status ping() override;

  /// The schema version the database is at.
  StatusOr<int> schema_version();
  /// The payload of this store's NOTIFYs (random, one per store object): its front end's
  /// listener skips its own announcements (server/pg_listener.h).
  const std::string& origin() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig::service
