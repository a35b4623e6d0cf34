#pragma once
// The job as the store keeps it: plain data, no protobuf (to_proto in server/services.cpp maps it
// to scanrig.v1.Job). States and their meaning are those of proto/scanrig/v1/job.proto.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "proto/contract/ids.h"
#include "proto/contract/level_report.h"

namespace scanrig::service {

/// Same numbers as scanrig.v1.JobState.
enum class JobState : int {
  kUnspecified = 0,
  kQueued = 1,
  kRunning = 2,
  kSucceeded = 3,
  kFailed = 4,
  kCancelled = 5,
};

inline bool is_terminal(JobState s) {
  return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled;
}
std::string_view state_name(JobState s);  ///< "QUEUED", "RUNNING", ...

struct ArtifactRecord {
  std::string name;  ///< file name, no slashes
  int64_t size = 0;  ///< bytes
  BlobDigest digest;
};

/// One row of the job's per-level table, as the worker reported it.
using LevelRecord = LevelReportRow;

struct JobRecord {
  JobId id;
  TenantId tenant;
  std::string idempotency_key;  ///< "" = none
  /// SHA-256 over everything the submit asked for (template, settings, landmarks, scan
  /// digest and size): an idempotent retry must match it exactly.
  std::string request_digest;
  JobState state = JobState::kQueued;

  std::string template_name;
  std::string settings_json;
  std::string landmarks_json;
  BlobDigest scan_digest;
  int64_t scan_size = 0;

  int attempt = 0;  ///< leases granted so far
  int max_attempts = 3;
  LeaseToken lease_token;  ///< of the current (or last) attempt; "" before the first lease
  WorkerId lease_worker;
  int64_t lease_expires_ms = 0;
  int64_t not_before_ms = 0;  ///< a QUEUED job is not leased before this (retry backoff)

  std::string stage;  ///< progress of the current attempt
  double fraction = 0;
  std::string progress_message;
  int64_t progress_ms = 0;

  std::string error_code;  ///< absl code name; "" = no error
  std::string error_message;
  bool error_retryable = false;

  std::vector<ArtifactRecord> artifacts;  ///< results of the accepted completion
  std::vector<LevelRecord> levels;

  int64_t created_ms = 0;
  int64_t updated_ms = 0;
  int64_t finished_ms = 0;
  /// When the retention policy deleted the job's scan and artifacts (server/retention.h); 0
  /// while they are kept. The record itself stays until its own age runs out.
  int64_t files_deleted_ms = 0;
  int64_t seq = 0;  ///< store-assigned, increasing with submission order (list order, paging)
};

}  // namespace scanrig::service
