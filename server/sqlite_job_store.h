#pragma once
// The one-machine job store: one SQLite file, one connection, owned by the front end (the only
// writer; workers go through gRPC). SQLite 3.40 has the WAL-reset race between concurrent
// writers (fixed only in 3.51.3; docs/architecture.md, "Durability"), so there is exactly one
// read-write connection, guarded by a mutex, and a lock file keeps a second front end off the same
// file.
//
//   SqliteJobStore store;
//   if (Status s = store.open(data_dir + "/jobs.db"); !s.ok()) return s;  // WAL, FULL, checked
//   StatusOr<InsertOutcome> made = store.insert_job(record);
//
// Durability: journal_mode=WAL with synchronous=FULL, so a commit is on disk (WAL fsynced)
// before the call returns; every write is one BEGIN IMMEDIATE transaction, so a writer never
// gets SQLITE_BUSY half-way through.
#include <memory>
#include <mutex>
#include <string>

#include "server/job_store.h"

struct sqlite3;

namespace scanrig::service {

class SqliteJobStore final : public JobStore {
 public:
  SqliteJobStore();
  ~SqliteJobStore() override;
  SqliteJobStore(const SqliteJobStore&) = delete;
  SqliteJobStore& operator=(const SqliteJobStore&) = delete;

  /// Opens (creating) the database, applies the pragmas and reads them back: refuses to run
  /// unless journal_mode is wal and synchronous is FULL. `read_only` opens without the lock
  /// file and without writing (inspection tools and tests).
  Status open(const std::string& path, bool read_only = false);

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

  /// PRAGMA integrity_check == "ok".
  Status check_integrity();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::mutex mutex_;  // one connection: every statement runs under it
};

}  // namespace scanrig::service
