#pragma once
// Retention: a finished job's scan and artifacts are deleted after a configured age (or when
// an operator asks for a tenant's), and later its record; blobs no stored job keeps are
// collected. One sweep does both, and the front end
// runs it every retention.sweep_interval_ms while uploads and jobs go on (docs/architecture.md,
// "Storage").
//
//   RetentionSettings r;                       // from the config's "retention" section
//   r.defaults = {.files_ms = 30 * kDayMs, .records_ms = 365 * kDayMs};
//   r.tenants["booth-7"] = {.files_ms = 7 * kDayMs};
//   StatusOr<StorageSweepReport> done = sweep_storage(store, blobs, r, now_unix_ms);
//
// A blob a live job needs is never collected: the references are read from the store after
// the sweep's start, and a blob written or re-committed (BlobStore re-dates a blob it finds
// already stored) within blob_grace_ms before that start is spared, which covers the moment
// between an upload's commit and the job that names it.
#include <cstdint>
#include <map>
#include <string>

#include "core/status.h"
#include "proto/contract/ids.h"
#include "server/blob_store.h"

namespace scanrig::service {

class JobStore;

inline constexpr int64_t kDayMs = 24ll * 3600 * 1000;

struct RetentionPolicy {
  /// Age since the job finished after which its scan and artifacts are deleted (the record
  /// says when; downloads are refused from then on). 0: kept.
  int64_t files_ms = 0;
  /// Age since the job finished after which its record is deleted too. 0: kept.
  int64_t records_ms = 0;
};

struct RetentionSettings {
  RetentionPolicy defaults;                        ///< every tenant without its own entry
  std::map<std::string, RetentionPolicy> tenants;  ///< by tenant name
  /// How often the front end sweeps. Each sweep lists the blob folder once.
  int64_t sweep_interval_ms = 60'000;
  /// A blob written less than this long before a sweep starts is spared even when nothing
  /// names it yet: far longer than an upload's commit takes to become a job.
  int64_t blob_grace_ms = 10 * 60'000;

  Status validate() const;
  const RetentionPolicy& policy_of(const TenantId& tenant) const;
};

struct StorageSweepReport {
  int64_t jobs_files_deleted = 0;  ///< jobs whose scan and artifacts were let go
  int64_t records_deleted = 0;
  CollectReport blobs;
};

/// One sweep at `now_ms` (Unix time, ms: blob files are dated by the system clock).
StatusOr<StorageSweepReport> sweep_storage(JobStore& store, BlobStore& blobs,
                                           const RetentionSettings& settings, int64_t now_ms);

struct TenantErasureReport {
  int64_t jobs_files_deleted = 0;  ///< finished jobs whose scan and artifacts this call let go
  int64_t jobs_live = 0;           ///< the tenant's jobs not finished yet: left as they are
  CollectReport blobs;
};

/// An operator's request to delete a tenant's files now: every finished job of `tenant` has
/// its scan and artifacts deleted as files_ms would (the record stays; downloads are refused
/// from then on), then the blobs nothing keeps are collected as a sweep collects them. A blob
/// another job still keeps (another tenant's same scan) stays; one written less than
/// blob_grace_ms ago (a job that has just finished) goes at a later sweep. Jobs still QUEUED
/// or RUNNING are counted and left: cancel them and ask again.
StatusOr<TenantErasureReport> erase_tenant_files(JobStore& store, BlobStore& blobs,
                                                 const RetentionSettings& settings,
                                                 const TenantId& tenant, int64_t now_ms);

}  // namespace scanrig::service
