#pragma once
// Storage quotas: the bytes of blobs kept in total and per tenant, checked when an upload
// declares its size, before a byte of it is stored. A tenant is charged the scans and
// artifacts its jobs keep (JobStore::tenant_bytes) plus its uploads in flight; the total is
// the blob folder's bytes (BlobStore::stored_bytes) plus every upload in flight.
//
//   StorageBudget budget(blobs, store, limits.max_stored_bytes,
//                        limits.max_stored_bytes_per_tenant);
//   SCANRIG_ASSIGN_OR_RETURN(StorageBudget::Hold hold, budget.reserve(tenant, declared_bytes));
//   ... upload, commit, record the job ...   // RESOURCE_EXHAUSTED above; the hold ends when
//                                            // dropped, once the bytes are in the store
#include <cstdint>
#include <map>
#include <mutex>

#include "core/status.h"
#include "proto/contract/ids.h"

namespace scanrig::service {

class BlobStore;
class JobStore;

class StorageBudget {
 public:
  /// A limit of 0 means none.
  StorageBudget(const BlobStore& blobs, JobStore& store, int64_t max_total_bytes,
                int64_t max_tenant_bytes)
      : blobs_(blobs), store_(store), max_total_(max_total_bytes), max_tenant_(max_tenant_bytes) {}

  /// Bytes promised to one upload while alive.
  class Hold {
   public:
    Hold() = default;
    Hold(StorageBudget* owner, TenantId tenant, int64_t bytes)
        : owner_(owner), tenant_(std::move(tenant)), bytes_(bytes) {}
    Hold(Hold&& other) noexcept { *this = std::move(other); }
    Hold& operator=(Hold&& other) noexcept;
    Hold(const Hold&) = delete;
    Hold& operator=(const Hold&) = delete;
    ~Hold() { end(); }

   private:
    void end();
    StorageBudget* owner_ = nullptr;
    TenantId tenant_;
    int64_t bytes_ = 0;
  };

  /// Holds `bytes` for an upload of `tenant`, or ResourceExhausted naming the quota it would
  /// pass (limits.max_stored_bytes or limits.max_stored_bytes_per_tenant) and what is used.
  StatusOr<Hold> reserve(const TenantId& tenant, int64_t bytes);
  /// Bytes held by uploads in flight, in total.
  int64_t held_bytes() const;

 private:
  void release(const TenantId& tenant, int64_t bytes);

  const BlobStore& blobs_;
  JobStore& store_;
  const int64_t max_total_;
  const int64_t max_tenant_;
  mutable std::mutex mutex_;
  int64_t held_total_ = 0;
  std::map<TenantId, int64_t> held_;
};

}  // namespace scanrig::service
