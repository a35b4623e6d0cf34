#pragma once
// Caps on untrusted input at the front end, and the per-tenant upload slots.
//
//   UploadSlots slots(4);
//   StatusOr<UploadSlots::Slot> slot = slots.acquire(tenant);  // RESOURCE_EXHAUSTED at the cap
//   ... upload ...                                              // the slot is freed on scope exit
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/ids.h"
#include "server/job_queue.h"

namespace scanrig::service {

struct ServiceLimits {
  /// Largest scan accepted, bytes. Draco scans of people are tens of MB.
  int64_t max_scan_bytes = 512ll << 20;
  /// Landmarks (points + rays) per job; the vocabulary has fewer than 100 names.
  int max_landmarks = 256;
  /// Size of the landmark and settings JSON, bytes.
  int64_t max_landmarks_bytes = 1 << 20;
  int64_t max_settings_bytes = 64 << 10;
  /// Uploads (SubmitJob streams) one tenant may have open at once.
  int max_concurrent_uploads_per_tenant = 4;
  /// A chunk of an upload, bytes (the protocol's 1 MiB).
  int64_t max_chunk_bytes = 1 << 20;
  /// Longest a WatchJob stream is kept open, ms (the client reconnects after it).
  int64_t max_watch_ms = 10 * 60 * 1000;
  /// An upload that sends nothing for this long is aborted, ms.
  int64_t upload_idle_timeout_ms = 30'000;

  Status validate() const;
};

/// Checks a submit header before any byte is stored: template known, sizes and counts under
/// the caps, landmarks and settings parse as JSON objects, digest well formed. The message
/// names the field and the limit.
Status check_submit(const SubmitSpec& spec, const ServiceLimits& limits,
                    const std::vector<std::string>& templates);

class UploadSlots {
 public:
  explicit UploadSlots(int per_tenant) : per_tenant_(per_tenant) {}

  /// Holds one slot of a tenant while alive.
  class Slot {
   public:
    Slot(UploadSlots* owner, TenantId tenant) : owner_(owner), tenant_(std::move(tenant)) {}
    Slot(Slot&& other) noexcept : owner_(other.owner_), tenant_(std::move(other.tenant_)) {
      other.owner_ = nullptr;
    }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    Slot& operator=(Slot&&) = delete;
    ~Slot() {
      if (owner_) owner_->release(tenant_);
    }

   private:
    UploadSlots* owner_;
    TenantId tenant_;
  };

  StatusOr<Slot> acquire(const TenantId& tenant);
  int in_use(const TenantId& tenant) const;

 private:
  void release(const TenantId& tenant);
  int per_tenant_;
  mutable std::mutex mutex_;
  std::map<TenantId, int> open_;
};

}  // namespace scanrig::service
