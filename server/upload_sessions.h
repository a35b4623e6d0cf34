#pragma once
// Resumable uploads of a job's scan, for clients on flaky links (booths uploading 100 MB
// scans): the header is checked and the quota held when the session is created, bytes are
// appended at the offset the server has committed, a dropped connection loses only what had
// not arrived, and the job is created only once the digest of the whole scan matches. The one
// mechanism behind the HTTP gateway's /v1/uploads and the gRPC CreateUpload/AppendUpload/
// FinishUpload calls (docs/http_api.md).
//
//   UploadSessions uploads(queue, blobs, storage, upload_slots, limits, templates, clock);
//   StatusOr<UploadCreated> made = uploads.create(who, spec);      // or made->existing_job
//   StatusOr<UploadAppender> a = uploads.begin_append(who, made->upload.id, /*offset=*/0);
//   a->append(piece); ...                                          // as the bytes arrive
//   // the connection drops; later:
//   StatusOr<UploadInfo> info = uploads.get(who, id);              // info->committed_bytes
//   a = uploads.begin_append(who, id, info->committed_bytes);  ...
//   StatusOr<SubmitOutcome> job = uploads.finish(who, id);         // digest checked, job queued
//
// Thread-safe. A session lives in this front end's memory: it does not survive a restart (its
// bytes are an uncommitted blob, which the blob store removes then), and a client of several
// front ends must keep to one for an upload. Another tenant's session is NotFound, like a
// missing one.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "server/clock.h"
#include "server/job_queue.h"
#include "server/limits.h"

namespace scanrig::service {

class BlobStore;
class StorageBudget;

struct UploadInfo {
  UploadId id;
  int64_t size = 0;             ///< the scan's declared size, bytes
  int64_t committed_bytes = 0;  ///< received and kept; the next append starts here
  BlobDigest scan_digest;       ///< declared SHA-256 of the whole scan
  int64_t expires_ms = 0;       ///< dropped at this time (Unix ms) unless bytes arrive
};

struct UploadCreated {
  std::optional<UploadInfo> upload;       ///< the new session, or
  std::optional<JobRecord> existing_job;  ///< the job an idempotent retry names: no upload
};

class UploadSessions;

/// Appends to one session; at most one per session at a time. Bytes it appended stay
/// committed when it is dropped, whether or not the connection finished its request.
class UploadAppender {
 public:
  struct Session;  ///< one session's state (server/upload_sessions.cpp)

  UploadAppender(UploadAppender&& other) noexcept;
  UploadAppender& operator=(UploadAppender&&) = delete;
  UploadAppender(const UploadAppender&) = delete;
  ~UploadAppender();
  /// ResourceExhausted (nothing appended) if the bytes would pass the declared size.
  Status append(std::string_view bytes);
  int64_t committed_bytes() const;

 private:
  friend class UploadSessions;
  UploadAppender(UploadSessions* owner, std::shared_ptr<Session> session)
      : owner_(owner), session_(std::move(session)) {}
  UploadSessions* owner_;
  std::shared_ptr<Session> session_;
};

class UploadSessions {
 public:
  UploadSessions(JobQueue& queue, BlobStore& blobs, StorageBudget& storage, StreamSlots& slots,
                 const ServiceLimits& limits, std::vector<std::string> templates,
                 const Clock& clock);
  ~UploadSessions();
  UploadSessions(const UploadSessions&) = delete;
  UploadSessions& operator=(const UploadSessions&) = delete;

  /// Checks the header (check_submit) before any byte is stored, answers an idempotent retry
  /// with its job, else holds one of the tenant's upload slots and the declared bytes of the
  /// storage quota (RESOURCE_EXHAUSTED when either is used up) and opens the session.
  StatusOr<UploadCreated> create(const Principal& who, const SubmitSpec& spec);
  StatusOr<UploadInfo> get(const Principal& who, const UploadId& id);
  /// FailedPrecondition unless `offset` is the committed byte count (the message says which
  /// it is); Aborted while another append to the session runs.
  StatusOr<UploadAppender> begin_append(const Principal& who, const UploadId& id, int64_t offset);
  /// Verifies the size and SHA-256 of the whole scan (InvalidArgument, and the session is
  /// dropped), stores it and queues the job. The session ends either way but on Aborted
  /// (an append is running) and FailedPrecondition (bytes missing: append them first).
  StatusOr<SubmitOutcome> finish(const Principal& who, const UploadId& id);
  /// Drops the session and its bytes.
  Status abort(const Principal& who, const UploadId& id);
  /// Drops the sessions idle for limits.upload_session_idle_ms; how many. Also run by the
  /// other calls, so an idle session never outlives the next one by long.
  int sweep_idle();
  size_t open() const;

 private:
  friend class UploadAppender;
  using Session = UploadAppender::Session;
  StatusOr<std::shared_ptr<Session>> find(const Principal& who, const UploadId& id);
  void end_append(Session& session);

  JobQueue& queue_;
  BlobStore& blobs_;
  StorageBudget& storage_;
  StreamSlots& slots_;
  const ServiceLimits limits_;
  const std::vector<std::string> templates_;
  const Clock& clock_;
  mutable std::mutex mutex_;
  std::map<UploadId, std::shared_ptr<Session>> sessions_;
};

}  // namespace scanrig::service
