#pragma once
// Caps on untrusted input at the front end, and the per-tenant stream slots.
//
//   StreamSlots uploads("uploads", 4);
//   StatusOr<StreamSlots::Slot> slot = uploads.acquire(tenant);  // RESOURCE_EXHAUSTED at the cap
//   ... upload ...                                               // freed when the slot is dropped
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/status.h"
#include "proto/contract/ids.h"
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
  /// WatchJob streams one tenant may have open at once. A watch holds no thread (it is a
  /// callback stream), so the cap bounds memory and store reads, not threads.
  int max_watch_streams_per_tenant = 32;
  /// GetArtifact downloads one tenant may have open at once.
  int max_download_streams_per_tenant = 8;
  /// Longest a WatchJob stream is kept open, ms (the client reconnects after it).
  int64_t max_watch_ms = 10 * 60 * 1000;
  /// An upload (SubmitJob or a worker's UploadArtifact) that sends nothing for this long is
  /// cut with DEADLINE_EXCEEDED and nothing of it is stored, ms.
  int64_t upload_idle_timeout_ms = 30'000;
  /// A resumable upload session (server/upload_sessions.h) that receives nothing for this long
  /// is dropped with its bytes, ms. Long enough for a booth to reconnect; it holds one of the
  /// tenant's upload slots and its declared bytes of the storage quota meanwhile.
  int64_t upload_session_idle_ms = 15 * 60 * 1000;
  /// Bytes of blobs the service keeps in all (scans, artifacts, uploads in flight); 0: no cap
  /// but the disk's. An upload that would pass it is refused before it is stored.
  int64_t max_stored_bytes = 0;
  /// Bytes one tenant's jobs may keep (its scans and artifacts, its uploads in flight); 0: no
  /// cap. The retention policy (server/retention.h) is what frees them.
  int64_t max_stored_bytes_per_tenant = 0;

  Status validate() const;
};

/// Checks a submit header before any byte is stored: template known, sizes and counts under
/// the caps, landmarks parse as a JSON object, the settings as the pipeline parses and
/// validates them (every stage's), digest well formed. The message
/// names the field and the limit.
Status check_submit(const SubmitSpec& spec, const ServiceLimits& limits,
                    const std::vector<std::string>& templates);

/// Counts one kind of open stream per tenant; thread-safe.
class StreamSlots {
 public:
  /// `kind` names the streams in the refusal ("uploads", "watch streams").
  StreamSlots(std::string kind, int per_tenant) : kind_(std::move(kind)), per_tenant_(per_tenant) {}

  /// Holds one slot of a tenant while alive.
  class Slot {
   public:
    Slot() = default;
    Slot(StreamSlots* owner, TenantId tenant) : owner_(owner), tenant_(std::move(tenant)) {}
    Slot(Slot&& other) noexcept : owner_(other.owner_), tenant_(std::move(other.tenant_)) {
      other.owner_ = nullptr;
    }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    Slot& operator=(Slot&& other) noexcept {
      if (this != &other) {
        if (owner_) owner_->release(tenant_);
        owner_ = other.owner_;
        tenant_ = std::move(other.tenant_);
        other.owner_ = nullptr;
      }
      return *this;
    }
    ~Slot() {
      if (owner_) owner_->release(tenant_);
    }

   private:
    StreamSlots* owner_ = nullptr;
    TenantId tenant_;
  };

  StatusOr<Slot> acquire(const TenantId& tenant);
  int in_use(const TenantId& tenant) const;

 private:
  void release(const TenantId& tenant);
  std::string kind_;
  int per_tenant_;
  mutable std::mutex mutex_;
  std::map<TenantId, int> open_;
};

}  // namespace scanrig::service
