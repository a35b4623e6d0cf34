#include "server/pg_blob_store.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <vector>

#include "proto/contract/sha256.h"
#include "server/pg_connection.h"

namespace scanrig::service {
namespace {

int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A text[] literal of hex digests (no quoting needed).
std::string text_array(const std::vector<std::string>& items) {
  std::string out = "{";
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ',';
    out += items[i];
  }
  return out + "}";
}

constexpr const char* kPutChunkSql =
    "INSERT INTO blob_chunk_data(digest, size, data, touched_ms) VALUES ($1, $2, $3, $4) "
    "ON CONFLICT (digest) DO UPDATE SET touched_ms = EXCLUDED.touched_ms";

// Chunks no blob names; $1: only those untouched since then.
constexpr const char* kUnnamedChunksWhere =
    "NOT EXISTS (SELECT 1 FROM blob_chunks b WHERE b.chunk = c.digest)";

}  // namespace

namespace {

class PgBlobWriter final : public BlobWriter {
 public:
  PgBlobWriter(PgPool& pool, std::atomic<int64_t>& stored_bytes, int64_t expected_size)
      : pool_(pool), stored_bytes_(stored_bytes), expected_size_(expected_size) {}

  ~PgBlobWriter() override {
    if (!committed_) discard_chunks();
  }

  Status append(std::string_view bytes) override {
    if (closed_) return absl::FailedPreconditionError("blob writer is closed");
    SCANRIG_RETURN_IF_ERROR(check_blob_append(written_, bytes.size(), expected_size_));
    hash_.update(bytes);
    written_ += static_cast<int64_t>(bytes.size());
    while (!bytes.empty()) {
      const size_t take = std::min(bytes.size(), kPgBlobChunkBytes - pending_.size());
      pending_.append(bytes.substr(0, take));
      bytes.remove_prefix(take);
      if (pending_.size() == kPgBlobChunkBytes) SCANRIG_RETURN_IF_ERROR(flush());
    }
    return absl::OkStatus();
  }

  StatusOr<BlobWriteResult> commit(const BlobDigest& expected) override {
    if (closed_) return absl::FailedPreconditionError("blob writer is closed");
    closed_ = true;
    const BlobDigest actual = hash_.finish();
    SCANRIG_RETURN_IF_ERROR(check_blob_commit(written_, expected_size_, actual, expected));
    if (!pending_.empty()) SCANRIG_RETURN_IF_ERROR(flush());
    const std::set<std::string> distinct(chunks_.begin(), chunks_.end());
    const int64_t now = unix_ms();
    auto db = pool_.take();
    SCANRIG_ASSIGN_OR_RETURN(const bool inserted, db->txn([&]() -> StatusOr<bool> {
      // Re-dated and row-locked first: a collection of these chunks either finished before
      // (then one is missing here) or waits for this commit and finds them recent.
      SCANRIG_ASSIGN_OR_RETURN(
          PgResult touched,
          db->exec("UPDATE blob_chunk_data SET touched_ms = $1 WHERE digest = ANY($2::text[])",
                   {pg_num(now), text_array({distinct.begin(), distinct.end()})}));
      if (touched.affected() != static_cast<int64_t>(distinct.size())) {
        return absl::UnavailableError("a chunk of blob " + actual.value() +
                                      " was collected during its upload; upload it again");
      }
      SCANRIG_ASSIGN_OR_RETURN(
          PgResult row, db->exec("INSERT INTO blobs(digest, size, chunk_bytes, touched_ms) "
                                 "VALUES ($1, $2, $3, $4) ON CONFLICT (digest) DO UPDATE SET "
                                 "touched_ms = EXCLUDED.touched_ms RETURNING (xmax = 0)",
                                 {actual.value(), pg_num(written_),
                                  pg_num(int64_t{kPgBlobChunkBytes}), pg_num(now)}));
      const bool fresh = row.rows() == 1 && row.text(0, 0) == "t";
      if (fresh && !chunks_.empty()) {
        SCANRIG_RETURN_IF_ERROR(
            db->exec("INSERT INTO blob_chunks(blob, idx, chunk) SELECT $1, ord - 1, c FROM "
                     "unnest($2::text[]) WITH ORDINALITY AS t(c, ord)",
                     {actual.value(), text_array(chunks_)})
                .status());
      }
      return fresh;
    }));
    committed_ = true;
    if (inserted) stored_bytes_ += written_;
    return BlobWriteResult{actual, written_, !inserted};
  }

  int64_t bytes_written() const override { return written_; }

 private:
  Status flush() {
    const BlobDigest digest = sha256_of(pending_);
    auto db = pool_.take();
    SCANRIG_RETURN_IF_ERROR(db->exec(kPutChunkSql,
                                     {digest.value(), pg_num(static_cast<int64_t>(pending_.size())),
                                      pending_, pg_num(unix_ms())},
                                     {/*binary_param=*/2})
                                .status());
    chunks_.push_back(digest.value());
    pending_.clear();
    return absl::OkStatus();
  }

  // The chunks of an upload that did not commit, unless a blob names them (best effort: the
  // collector removes what is left).
  void discard_chunks() {
    if (chunks_.empty()) return;
    auto db = pool_.take();
    (void)db->exec(std::string("DELETE FROM blob_chunk_data c WHERE digest = ANY($1::text[]) "
                               "AND ") +
                       kUnnamedChunksWhere,
                   {text_array(chunks_)});
  }

  PgPool& pool_;
  std::atomic<int64_t>& stored_bytes_;
  int64_t expected_size_;
  int64_t written_ = 0;
  bool closed_ = false, committed_ = false;
  std::string pending_;
  std::vector<std::string> chunks_;  // digests, in order
  Sha256 hash_;
};

class PgBlobReader final : public BlobReader {
 public:
  PgBlobReader(PgPool& pool, BlobDigest digest, int64_t size, int64_t chunk_bytes)
      : pool_(pool), digest_(std::move(digest)), size_(size), chunk_bytes_(chunk_bytes) {}

  StatusOr<std::string> read(size_t max_bytes) override {
    if (position_ >= size_ || max_bytes == 0) return std::string();
    const int64_t index = position_ / chunk_bytes_;
    if (index != cached_index_) SCANRIG_RETURN_IF_ERROR(fetch(index));
    const auto offset = static_cast<size_t>(position_ - index * chunk_bytes_);
    if (offset >= cached_.size()) {
      return absl::DataLossError("blob " + digest_.value() + " is shorter than its size");
    }
    std::string out = cached_.substr(offset, max_bytes);
    position_ += static_cast<int64_t>(out.size());
    return out;
  }

  Status seek(int64_t offset) override {
    if (offset < 0 || offset > size_) {
      return absl::OutOfRangeError("cannot seek blob to " + std::to_string(offset));
    }
    position_ = offset;
    return absl::OkStatus();
  }

 private:
  Status fetch(int64_t index) {
    auto db = pool_.take();
    SCANRIG_ASSIGN_OR_RETURN(
        PgResult r, db->exec("SELECT c.digest, c.data FROM blob_chunks b JOIN blob_chunk_data c "
                             "ON c.digest = b.chunk WHERE b.blob = $1 AND b.idx = $2",
                             {digest_.value(), pg_num(index)}, {-1, /*binary_result=*/true}));
    if (r.rows() == 0) {
      return absl::NotFoundError("blob " + digest_.value() + " is not stored (chunk " +
                                 std::to_string(index) + " missing)");
    }
    std::string data = r.text(0, 1);
    if (sha256_of(data).value() != r.text(0, 0)) {
      return absl::DataLossError("chunk " + std::to_string(index) + " of blob " + digest_.value() +
                                 " does not match its digest");
    }
    cached_ = std::move(data);
    cached_index_ = index;
    return absl::OkStatus();
  }

  PgPool& pool_;
  BlobDigest digest_;
  int64_t size_, chunk_bytes_;
  int64_t position_ = 0;
  int64_t cached_index_ = -1;
  std::string cached_;
};

}  // namespace

PgBlobStore::PgBlobStore() = default;
PgBlobStore::~PgBlobStore() = default;

Status PgBlobStore::connect(const std::string& conninfo, int connections) {
  if (pool_) return absl::FailedPreconditionError("blob store already connected");
  if (connections < 1) return absl::InvalidArgumentError("need at least one connection");
  pool_ = std::make_unique<PgPool>(conninfo, connections);
  auto db = pool_->take();
  SCANRIG_RETURN_IF_ERROR(db->connect());
  SCANRIG_RETURN_IF_ERROR(pg_migrate(*db));
  SCANRIG_ASSIGN_OR_RETURN(PgResult r, db->exec("SELECT COALESCE(SUM(size), 0) FROM blobs"));
  stored_bytes_ = r.i64(0, 0);
  return absl::OkStatus();
}

StatusOr<std::unique_ptr<BlobWriter>> PgBlobStore::begin_write(int64_t expected_size) {
  if (!pool_) return absl::FailedPreconditionError("blob store not connected");
  if (expected_size < 0) return absl::InvalidArgumentError("negative blob size");
  return std::unique_ptr<BlobWriter>(
      std::make_unique<PgBlobWriter>(*pool_, stored_bytes_, expected_size));
}

bool PgBlobStore::contains(const BlobDigest& digest) const { return size_of(digest).ok(); }

StatusOr<int64_t> PgBlobStore::size_of(const BlobDigest& digest) const {
  if (!digest.well_formed()) return absl::InvalidArgumentError("malformed digest");
  if (!pool_) return absl::FailedPreconditionError("blob store not connected");
  auto db = pool_->take();
  SCANRIG_ASSIGN_OR_RETURN(PgResult r,
                           db->exec("SELECT size FROM blobs WHERE digest = $1", {digest.value()}));
  if (r.rows() == 0) return absl::NotFoundError("blob " + digest.value() + " is not stored");
  return r.i64(0, 0);
}

StatusOr<std::unique_ptr<BlobReader>> PgBlobStore::open(const BlobDigest& digest) const {
  if (!digest.well_formed()) return absl::InvalidArgumentError("malformed digest");
  if (!pool_) return absl::FailedPreconditionError("blob store not connected");
  auto db = pool_->take();
  SCANRIG_ASSIGN_OR_RETURN(
      PgResult r,
      db->exec("SELECT size, chunk_bytes FROM blobs WHERE digest = $1", {digest.value()}));
  if (r.rows() == 0) return absl::NotFoundError("blob " + digest.value() + " is not stored");
  return std::unique_ptr<BlobReader>(
      std::make_unique<PgBlobReader>(*pool_, digest, r.i64(0, 0), r.i64(0, 1)));
}

int64_t PgBlobStore::count_blobs() const {
  if (!pool_) return -1;
  auto db = pool_->take();
  auto r = db->exec("SELECT COUNT(*) FROM blobs");
  return r.ok() ? r->i64(0, 0) : -1;
}

int64_t PgBlobStore::count_temporary() const {
  if (!pool_) return -1;
  auto db = pool_->take();
  auto r =
      db->exec(std::string("SELECT COUNT(*) FROM blob_chunk_data c WHERE ") + kUnnamedChunksWhere);
  return r.ok() ? r->i64(0, 0) : -1;
}

StatusOr<CollectReport> PgBlobStore::collect(const std::unordered_set<std::string>& keep,
                                             int64_t untouched_since_ms) {
  if (!pool_) return absl::FailedPreconditionError("blob store not connected");
  CollectReport report;
  auto db = pool_->take();
  SCANRIG_ASSIGN_OR_RETURN(PgResult all, db->exec("SELECT digest, touched_ms FROM blobs"));
  for (int i = 0; i < all.rows(); ++i) {
    ++report.examined;
    const std::string digest = all.text(i, 0);
    if (keep.count(digest) > 0) continue;
    if (all.i64(i, 1) >= untouched_since_ms) {
      ++report.spared_recent;
      continue;
    }
    // Conditional on the date: a commit that re-dated the blob meanwhile keeps it.
    SCANRIG_ASSIGN_OR_RETURN(const int64_t freed, db->txn([&]() -> StatusOr<int64_t> {
      SCANRIG_ASSIGN_OR_RETURN(
          PgResult gone,
          db->exec("DELETE FROM blobs WHERE digest = $1 AND touched_ms < $2 RETURNING size",
                   {digest, pg_num(untouched_since_ms)}));
      if (gone.rows() == 0) return int64_t{-1};
      SCANRIG_RETURN_IF_ERROR(
          db->exec("DELETE FROM blob_chunks WHERE blob = $1", {digest}).status());
      return gone.i64(0, 0);
    }));
    if (freed < 0) {
      ++report.spared_recent;
      continue;
    }
    ++report.deleted;
    report.bytes_freed += freed;
  }
  // The chunks no blob names any more, or that an upload left, unless re-dated since the cut.
  SCANRIG_RETURN_IF_ERROR(
      db->exec(std::string("DELETE FROM blob_chunk_data c WHERE touched_ms < $1 AND ") +
                   kUnnamedChunksWhere,
               {pg_num(untouched_since_ms)})
          .status());
  SCANRIG_ASSIGN_OR_RETURN(PgResult bytes, db->exec("SELECT COALESCE(SUM(size), 0) FROM blobs"));
  stored_bytes_ = bytes.i64(0, 0);
  return report;
}

}  // namespace scanrig::service
