#include "server/upload_sessions.h"

#include <spdlog/spdlog.h>

#include <atomic>

#include "server/blob_store.h"
#include "server/storage_budget.h"

namespace scanrig::service {

struct UploadAppender::Session {
  UploadId id;
  TenantId tenant;
  SubmitSpec spec;
  StreamSlots::Slot slot;    // one of the tenant's uploads, until the session ends
  StorageBudget::Hold hold;  // the declared bytes, until the job's scan is stored
  std::unique_ptr<BlobWriter> writer;
  std::atomic<int64_t> committed{0};
  // Under UploadSessions::mutex_:
  bool appending = false;
  bool ended = false;
  int64_t touched_ms = 0;
};

UploadAppender::UploadAppender(UploadAppender&& other) noexcept
    : owner_(other.owner_), session_(std::move(other.session_)) {
  other.owner_ = nullptr;
}

UploadAppender::~UploadAppender() {
  if (owner_ && session_) owner_->end_append(*session_);
}

Status UploadAppender::append(std::string_view bytes) {
  Session& s = *session_;
  const int64_t at = s.committed.load();
  if (at + static_cast<int64_t>(bytes.size()) > s.spec.scan_size) {
    return absl::ResourceExhaustedError("the upload would pass the scan's declared size of " +
                                        std::to_string(s.spec.scan_size) + " bytes (" +
                                        std::to_string(at) + " committed, " +
                                        std::to_string(bytes.size()) + " more sent)");
  }
  SCANRIG_RETURN_IF_ERROR(s.writer->append(bytes));
  s.committed.store(at + static_cast<int64_t>(bytes.size()));
  return absl::OkStatus();
}

int64_t UploadAppender::committed_bytes() const { return session_->committed.load(); }

UploadSessions::UploadSessions(JobQueue& queue, BlobStore& blobs, StorageBudget& storage,
                               StreamSlots& slots, const ServiceLimits& limits,
                               std::vector<std::string> templates, const Clock& clock)
    : queue_(queue),
      blobs_(blobs),
      storage_(storage),
      slots_(slots),
      limits_(limits),
      templates_(std::move(templates)),
      clock_(clock) {}

UploadSessions::~UploadSessions() = default;

namespace {

UploadInfo info_of(const UploadAppender::Session& s, int64_t idle_ms) {
  return {s.id, s.spec.scan_size, s.committed.load(), s.spec.scan_digest, s.touched_ms + idle_ms};
}

Status not_found(const UploadId& id) {
  // The same answer for a missing session and another tenant's.
  return absl::NotFoundError("upload " + id.value().substr(0, 64) + " not found");
}

}  // namespace

StatusOr<UploadCreated> UploadSessions::create(const Principal& who, const SubmitSpec& spec) {
  sweep_idle();
  SCANRIG_RETURN_IF_ERROR(check_submit(spec, limits_, templates_));
  SCANRIG_ASSIGN_OR_RETURN(auto existing, queue_.find_idempotent(who, spec));
  if (existing.has_value()) return UploadCreated{std::nullopt, std::move(*existing)};
  auto s = std::make_shared<Session>();
  s->id = UploadId::generate();
  s->tenant = who.tenant;
  s->spec = spec;
  SCANRIG_ASSIGN_OR_RETURN(s->slot, slots_.acquire(who.tenant));
  SCANRIG_ASSIGN_OR_RETURN(s->hold, storage_.reserve(who.tenant, spec.scan_size));
  SCANRIG_ASSIGN_OR_RETURN(s->writer, blobs_.begin_write(spec.scan_size));
  std::lock_guard lock(mutex_);
  s->touched_ms = clock_.now_ms();
  sessions_[s->id] = s;
  return UploadCreated{info_of(*s, limits_.upload_session_idle_ms), std::nullopt};
}

StatusOr<std::shared_ptr<UploadAppender::Session>> UploadSessions::find(const Principal& who,
                                                                        const UploadId& id) {
  auto it = sessions_.find(id);
  if (it == sessions_.end() || !visible_to(who, it->second->tenant)) return not_found(id);
  return it->second;
}

StatusOr<UploadInfo> UploadSessions::get(const Principal& who, const UploadId& id) {
  sweep_idle();
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(auto s, find(who, id));
  return info_of(*s, limits_.upload_session_idle_ms);
}

StatusOr<UploadAppender> UploadSessions::begin_append(const Principal& who, const UploadId& id,
                                                      int64_t offset) {
  sweep_idle();
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(auto s, find(who, id));
  if (s->appending) {
    return absl::AbortedError("upload " + id.value() +
                              " is being appended to by another request; retry after it ends");
  }
  if (offset != s->committed.load()) {
    return absl::FailedPreconditionError(
        "upload " + id.value() + " has " + std::to_string(s->committed.load()) +
        " bytes committed; append from offset " + std::to_string(s->committed.load()) + ", not " +
        std::to_string(offset));
  }
  s->appending = true;
  s->touched_ms = clock_.now_ms();
  return UploadAppender(this, s);
}

void UploadSessions::end_append(Session& session) {
  std::lock_guard lock(mutex_);
  session.appending = false;
  session.touched_ms = clock_.now_ms();
}

StatusOr<SubmitOutcome> UploadSessions::finish(const Principal& who, const UploadId& id) {
  std::shared_ptr<Session> s;
  {
    std::lock_guard lock(mutex_);
    SCANRIG_ASSIGN_OR_RETURN(s, find(who, id));
    if (s->appending) {
      return absl::AbortedError("upload " + id.value() + " is still being appended to");
    }
    if (s->committed.load() < s->spec.scan_size) {
      return absl::FailedPreconditionError(
          "upload " + id.value() + " has " + std::to_string(s->committed.load()) + " of " +
          std::to_string(s->spec.scan_size) + " bytes; append the rest first");
    }
    sessions_.erase(id);  // ends here whatever follows; nobody else holds it now
  }
  auto stored = s->writer->commit(s->spec.scan_digest);
  if (!stored.ok()) {
    return absl::Status(stored.status().code(), "scan: " + std::string(stored.status().message()));
  }
  Principal owner = who;
  owner.tenant = s->tenant;  // an operator finishing another tenant's upload makes its job
  SCANRIG_ASSIGN_OR_RETURN(SubmitOutcome made, queue_.submit(owner, s->spec));
  spdlog::info("job={} submitted by tenant {} through upload {} ({} bytes{})", made.job.id.value(),
               s->tenant.value(), id.value(), s->spec.scan_size,
               made.deduplicated ? ", deduplicated" : "");
  return made;
}

Status UploadSessions::abort(const Principal& who, const UploadId& id) {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(auto s, find(who, id));
  if (s->appending) return absl::AbortedError("upload " + id.value() + " is being appended to");
  sessions_.erase(id);  // the writer's temporary file goes with the last reference
  return absl::OkStatus();
}

int UploadSessions::sweep_idle() {
  std::vector<std::shared_ptr<Session>> dropped;  // destroyed outside the lock
  std::lock_guard lock(mutex_);
  const int64_t now = clock_.now_ms();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    const Session& s = *it->second;
    if (!s.appending && now - s.touched_ms > limits_.upload_session_idle_ms) {
      spdlog::info("upload {} of tenant {} idle for {} ms: dropped with its {} bytes", s.id.value(),
                   s.tenant.value(), now - s.touched_ms, s.committed.load());
      dropped.push_back(it->second);
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  return static_cast<int>(dropped.size());
}

size_t UploadSessions::open() const {
  std::lock_guard lock(mutex_);
  return sessions_.size();
}

}  // namespace scanrig::service
