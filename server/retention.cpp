#include "server/retention.h"

#include <algorithm>
#include <unordered_set>

#include "server/job_store.h"

namespace scanrig::service {
namespace {

Status check(const RetentionPolicy& p, const std::string& where) {
  if (p.files_ms < 0 || p.records_ms < 0) {
    return absl::InvalidArgumentError(where + ": ages must be >= 0 ms");
  }
  if (p.records_ms > 0 && p.files_ms > p.records_ms) {
    return absl::InvalidArgumentError(where + ": files_ms (" + std::to_string(p.files_ms) +
                                      ") exceeds records_ms (" + std::to_string(p.records_ms) +
                                      "); a record cannot go before its files");
  }
  return absl::OkStatus();
}

// The youngest age at which any policy acts; 0 if none ever does.
int64_t youngest_age_ms(const RetentionSettings& s) {
  int64_t age = 0;
  auto take = [&](int64_t a) {
    if (a > 0 && (age == 0 || a < age)) age = a;
  };
  take(s.defaults.files_ms);
  take(s.defaults.records_ms);
  for (const auto& [tenant, p] : s.tenants) {
    take(p.files_ms);
    take(p.records_ms);
  }
  return age;
}

// Applies each finished job's policy; the jobs are read page by page, oldest first.
Status expire_jobs(JobStore& store, const RetentionSettings& settings, int64_t now_ms,
                   StorageSweepReport& report) {
  const int64_t youngest = youngest_age_ms(settings);
  if (youngest == 0) return absl::OkStatus();
  FinishedPage page;
  page.finished_before_ms = now_ms - youngest + 1;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(std::vector<JobRecord> jobs, store.finished_jobs(page));
    if (jobs.empty()) return absl::OkStatus();
    for (const JobRecord& job : jobs) {
      const RetentionPolicy& p = settings.policy_of(job.tenant);
      const int64_t age = now_ms - job.finished_ms;
      if (p.records_ms > 0 && age >= p.records_ms) {
        Status s = store.delete_job(job.id);
        if (!s.ok() && !absl::IsNotFound(s)) return s;
        report.records_deleted += s.ok() ? 1 : 0;
      } else if (p.files_ms > 0 && age >= p.files_ms && job.files_deleted_ms == 0) {
        auto updated = store.update_job(job.id, [&](JobRecord& j) {
          j.files_deleted_ms = now_ms;
          return absl::OkStatus();
        });
        if (!updated.ok() && !absl::IsNotFound(updated.status())) return updated.status();
        report.jobs_files_deleted += updated.ok() ? 1 : 0;
      }
    }
    page.after_finished_ms = jobs.back().finished_ms;
    page.after_seq = jobs.back().seq;
  }
}

// Deletes every blob no stored job keeps and that is older than the grace.
StatusOr<CollectReport> collect_unreferenced(JobStore& store, BlobStore& blobs,
                                             const RetentionSettings& settings, int64_t now_ms) {
  // The references are read after now_ms: whatever a job named before then is in the list,
  // and what was committed for a job named after it is younger than the grace.
  SCANRIG_ASSIGN_OR_RETURN(std::vector<BlobDigest> referenced, store.referenced_blobs());
  std::unordered_set<std::string> keep;
  for (const BlobDigest& d : referenced) keep.insert(d.value());
  return blobs.collect(keep, now_ms - settings.blob_grace_ms);
}

}  // namespace

Status RetentionSettings::validate() const {
  SCANRIG_RETURN_IF_ERROR(check(defaults, "retention"));
  for (const auto& [tenant, p] : tenants) {
    SCANRIG_RETURN_IF_ERROR(check(p, "retention.tenants." + tenant));
  }
  if (sweep_interval_ms <= 0) {
    return absl::InvalidArgumentError("retention.sweep_interval_ms must be > 0");
  }
  if (blob_grace_ms < 0) return absl::InvalidArgumentError("retention.blob_grace_ms must be >= 0");
  return absl::OkStatus();
}

const RetentionPolicy& RetentionSettings::policy_of(const TenantId& tenant) const {
  auto it = tenants.find(tenant.value());
  return it == tenants.end() ? defaults : it->second;
}

StatusOr<StorageSweepReport> sweep_storage(JobStore& store, BlobStore& blobs,
                                           const RetentionSettings& settings, int64_t now_ms) {
  StorageSweepReport report;
  SCANRIG_RETURN_IF_ERROR(expire_jobs(store, settings, now_ms, report));
  SCANRIG_ASSIGN_OR_RETURN(report.blobs, collect_unreferenced(store, blobs, settings, now_ms));
  return report;
}

StatusOr<TenantErasureReport> erase_tenant_files(JobStore& store, BlobStore& blobs,
                                                 const RetentionSettings& settings,
                                                 const TenantId& tenant, int64_t now_ms) {
  TenantErasureReport report;
  ListQuery page;
  page.tenant = tenant;
  page.limit = 500;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(std::vector<JobRecord> jobs, store.list_jobs(page));
    if (jobs.empty()) break;
    for (const JobRecord& listed : jobs) {
      // A terminal state is final, so a job listed as finished is still finished below; one
      // listed as live is left even if it has finished since (the operator asks again).
      if (!is_terminal(listed.state)) {
        ++report.jobs_live;
        continue;
      }
      if (listed.files_deleted_ms > 0) continue;
      bool erased = false;
      auto updated = store.update_job(listed.id, [&](JobRecord& j) {
        erased = j.files_deleted_ms == 0;
        if (erased) j.files_deleted_ms = now_ms;
        return absl::OkStatus();
      });
      if (!updated.ok() && !absl::IsNotFound(updated.status())) return updated.status();
      report.jobs_files_deleted += updated.ok() && erased ? 1 : 0;
    }
    page.before_seq = jobs.back().seq;
  }
  SCANRIG_ASSIGN_OR_RETURN(report.blobs, collect_unreferenced(store, blobs, settings, now_ms));
  return report;
}

}  // namespace scanrig::service
