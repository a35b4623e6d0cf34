#include "server/storage_budget.h"

#include <string>

#include "server/blob_store.h"
#include "server/job_store.h"

namespace scanrig::service {

StorageBudget::Hold& StorageBudget::Hold::operator=(Hold&& other) noexcept {
  if (this != &other) {
    end();
    owner_ = other.owner_;
    tenant_ = std::move(other.tenant_);
    bytes_ = other.bytes_;
    other.owner_ = nullptr;
  }
  return *this;
}

void StorageBudget::Hold::end() {
  if (owner_ != nullptr) owner_->release(tenant_, bytes_);
  owner_ = nullptr;
}

StatusOr<StorageBudget::Hold> StorageBudget::reserve(const TenantId& tenant, int64_t bytes) {
  // Read before the lock: the store has its own, and a slightly stale figure errs by at most
  // the uploads that finished meanwhile, whose holds are still counted until they end.
  int64_t tenant_kept = 0;
  if (max_tenant_ > 0) {
    SCANRIG_ASSIGN_OR_RETURN(tenant_kept, store_.tenant_bytes(tenant));
  }
  std::lock_guard lock(mutex_);
  if (max_total_ > 0) {
    const int64_t used = blobs_.stored_bytes() + held_total_;
    if (used + bytes > max_total_) {
      return absl::ResourceExhaustedError(
          "the service's storage is full: " + std::to_string(used) + " of " +
          std::to_string(max_total_) + " bytes used (limits.max_stored_bytes), " +
          std::to_string(bytes) + " more asked; nothing was stored");
    }
  }
  if (max_tenant_ > 0) {
    const int64_t used = tenant_kept + held_[tenant];
    if (used + bytes > max_tenant_) {
      return absl::ResourceExhaustedError(
          "tenant '" + tenant.value() + "' storage quota: " + std::to_string(used) + " of " +
          std::to_string(max_tenant_) + " bytes used (limits.max_stored_bytes_per_tenant), " +
          std::to_string(bytes) + " more asked; nothing was stored");
    }
  }
  held_total_ += bytes;
  held_[tenant] += bytes;
  return Hold(this, tenant, bytes);
}

int64_t StorageBudget::held_bytes() const {
  std::lock_guard lock(mutex_);
  return held_total_;
}

void StorageBudget::release(const TenantId& tenant, int64_t bytes) {
  std::lock_guard lock(mutex_);
  held_total_ -= bytes;
  auto it = held_.find(tenant);
  if (it != held_.end() && (it->second -= bytes) <= 0) held_.erase(it);
}

}  // namespace scanrig::service
