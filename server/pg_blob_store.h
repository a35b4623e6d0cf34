#pragma once
// Blobs in PostgreSQL, so that front ends on different machines serve each other's uploads:
// the BlobStore interface (server/blob_store.h) on the database the job store uses.
//
//   PgBlobStore blobs;
//   SCANRIG_RETURN_IF_ERROR(blobs.connect("host=db.internal dbname=scanrig"));
//   SCANRIG_ASSIGN_OR_RETURN(auto writer, blobs.begin_write(expected_size));
//   ... writer->append(chunk) ...; writer->commit(expected_digest);
//
// - Content-addressed twice over: a blob is named by the SHA-256 of its bytes and is a list of
//   chunks of kPgBlobChunkBytes (the last one shorter), each stored once under its own SHA-256
//   (blob_chunk_data), so identical blobs, and identical chunks of different blobs, take their
//   space once.
// - An upload writes its chunks as they fill; the commit verifies the whole blob's size and
//   digest first, and only then, in one transaction, re-dates the chunks it names (checking
//   that all are still there) and inserts the row naming the blob and its chunk list. A failed
//   or abandoned upload leaves only unnamed chunks, which it deletes (or the collector does).
// - Reads fetch one chunk at a time and check it against its digest (DataLoss if not).
// - collect() removes unreferenced blobs older than the cut, then chunks no blob names that
//   were not written or re-dated since: a commit re-dates (row-locks) its chunks before naming
//   them, so of a commit and a collection racing on a chunk one of them waits for the other,
//   and a commit whose chunk was collected first fails (UNAVAILABLE: upload again) instead of
//   naming a missing chunk.
// Thread-safe: calls share a small pool of connections.
#include <atomic>
#include <memory>
#include <string>

#include "server/blob_store.h"

namespace scanrig::service {

class PgPool;

inline constexpr int kPgBlobChunkBytes = 1 << 20;

class PgBlobStore final : public BlobStore {
 public:
  PgBlobStore();
  ~PgBlobStore() override;

  /// Connects with a libpq connection string (at most `connections` at once, opened as
  /// needed) and migrates the schema (server/pg_connection.h).
  Status connect(const std::string& conninfo, int connections = 4);

  StatusOr<std::unique_ptr<BlobWriter>> begin_write(int64_t expected_size) override;
  bool contains(const BlobDigest& digest) const override;
  StatusOr<int64_t> size_of(const BlobDigest& digest) const override;
  StatusOr<std::unique_ptr<BlobReader>> open(const BlobDigest& digest) const override;
  int64_t count_blobs() const override;
  /// Chunks no blob names: uploads in progress, or left by a crash.
  int64_t count_temporary() const override;
  /// The blobs' bytes as of this front end's last look: counted at open and after each
  /// collection, plus what this front end committed since.
  int64_t stored_bytes() const override { return stored_bytes_.load(); }
  StatusOr<CollectReport> collect(const std::unordered_set<std::string>& keep,
                                  int64_t untouched_since_ms) override;

 private:
  std::unique_ptr<PgPool> pool_;
  std::atomic<int64_t> stored_bytes_{0};
};

}  // namespace scanrig::service
