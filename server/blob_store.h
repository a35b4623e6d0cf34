#pragma once
// Blob stores (docs/blob_stores.md): the BlobStore interface, and FileBlobStore, which keeps
// content-addressed files: a blob's name is the SHA-256 of its bytes. Writes go to a temporary
// file, are fsynced, verified against the declared digest and size, renamed into place and the
// folder is fsynced, so a blob that exists is complete and correct even after a crash, and a
// crash mid-upload leaves only a temporary file (removed at the next start).
//
//   FileBlobStore blobs("/var/lib/scanrig/blobs");
//   SCANRIG_RETURN_IF_ERROR(blobs.init());
//   SCANRIG_ASSIGN_OR_RETURN(auto writer, blobs.begin_write(expected_size));
//   for (chunk : stream) SCANRIG_RETURN_IF_ERROR(writer->append(chunk));
//   SCANRIG_ASSIGN_OR_RETURN(BlobWriteResult stored, writer->commit(expected_digest));
//   // dropping an uncommitted writer deletes its temporary file
//
// Thread-safe: writers are independent; the same digest committed twice at once is harmless
// (rename is atomic and both contents are identical). collect() deletes unreferenced blobs
// while uploads run: a commit re-dates a blob it finds already stored, and the collector spares
// every blob dated after the moment its list of references was read (server/retention.h).
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_set>

#include "core/status.h"
#include "proto/contract/ids.h"

namespace scanrig::service {

struct BlobWriteResult {
  BlobDigest digest;
  int64_t size = 0;
  bool already_stored = false;  ///< the content existed; nothing new was written
};

class BlobWriter {
 public:
  virtual ~BlobWriter() = default;
  /// Appends bytes; ResourceExhausted past the size declared to begin_write().
  virtual Status append(std::string_view bytes) = 0;
  /// Verifies the size and digest (InvalidArgument naming the mismatch) and stores the blob.
  virtual StatusOr<BlobWriteResult> commit(const BlobDigest& expected) = 0;
  virtual int64_t bytes_written() const = 0;
};

/// The checks every BlobWriter makes: no append past the size declared to begin_write
/// (ResourceExhausted) ...
Status check_blob_append(int64_t written, size_t more, int64_t declared_size);
/// ... and at the commit, exactly the declared size and the declared digest (InvalidArgument
/// naming the mismatch).
Status check_blob_commit(int64_t written, int64_t declared_size, const BlobDigest& actual,
                         const BlobDigest& declared);

struct CollectReport {
  int64_t examined = 0;       ///< blobs looked at
  int64_t deleted = 0;        ///< unreferenced and old enough: removed
  int64_t spared_recent = 0;  ///< unreferenced but written or re-committed too recently
  int64_t bytes_freed = 0;
};

class BlobReader {
 public:
  virtual ~BlobReader() = default;
  /// Up to `max_bytes` from the current position; empty at the end.
  virtual StatusOr<std::string> read(size_t max_bytes) = 0;
  virtual Status seek(int64_t offset) = 0;
};

/// Where blobs are kept: FileBlobStore below (a folder), or PgBlobStore
/// (server/pg_blob_store.h: PostgreSQL, for front ends on different machines). An object
/// store would fit the same way (docs/blob_stores.md).
class BlobStore {
 public:
  virtual ~BlobStore() = default;

  /// A writer for a blob of exactly `expected_size` bytes: ResourceExhausted if the store
  /// cannot hold it.
  virtual StatusOr<std::unique_ptr<BlobWriter>> begin_write(int64_t expected_size) = 0;
  /// Stores `bytes` (small blobs, tests).
  StatusOr<BlobWriteResult> put(std::string_view bytes);
  virtual bool contains(const BlobDigest& digest) const = 0;
  virtual StatusOr<int64_t> size_of(const BlobDigest& digest) const = 0;
  virtual StatusOr<std::unique_ptr<BlobReader>> open(const BlobDigest& digest) const = 0;
  /// Number of stored blobs and of uploads' leftovers (tests: "nothing was stored").
  virtual int64_t count_blobs() const = 0;
  virtual int64_t count_temporary() const = 0;
  /// Bytes of the stored blobs, kept up to date by commits and collect().
  virtual int64_t stored_bytes() const = 0;
  /// Deletes every blob whose digest is not in `keep` and that was last written or
  /// re-committed before `untouched_since_ms` (Unix time, ms). `keep` must have been read
  /// from the job store after that moment, so that a blob committed for a job the list does
  /// not show yet is too recent to go.
  virtual StatusOr<CollectReport> collect(const std::unordered_set<std::string>& keep,
                                          int64_t untouched_since_ms) = 0;
};

/// Blobs as files in a folder (one machine, or a folder front ends share).
class FileBlobStore final : public BlobStore {
 public:
  explicit FileBlobStore(std::string root);
  ~FileBlobStore() override;
  FileBlobStore(const FileBlobStore&) = delete;
  FileBlobStore& operator=(const FileBlobStore&) = delete;

  /// Creates the folders and deletes temporary files a crash left behind: all of them, or,
  /// in a folder other front ends share (their uploads in progress are there too), those
  /// last written more than `shared_stale_ms` ago.
  Status init(int64_t shared_stale_ms = 0);
  /// Its disk space is reserved now: ResourceExhausted if the disk or the file size limit
  /// cannot hold it.
  StatusOr<std::unique_ptr<BlobWriter>> begin_write(int64_t expected_size) override;
  bool contains(const BlobDigest& digest) const override;
  StatusOr<int64_t> size_of(const BlobDigest& digest) const override;
  StatusOr<std::unique_ptr<BlobReader>> open(const BlobDigest& digest) const override;
  /// The file holding a blob (it may not exist).
  std::string path_of(const BlobDigest& digest) const;
  int64_t count_blobs() const override;
  int64_t count_temporary() const override;

  /// Counted by init(), kept up to date by commits and collect().
  int64_t stored_bytes() const override { return stored_bytes_.load(); }
  StatusOr<CollectReport> collect(const std::unordered_set<std::string>& keep,
                                  int64_t untouched_since_ms) override;

  const std::string& root() const { return root_; }

 private:
  friend class FileBlobWriter;
  // Held by a commit's look-then-rename and by a collection's stat-then-unlink: in this
  // process (the mutex) and across the front ends that share the folder (flock on
  // root/collect.lock).
  class CollectLock {
   public:
    explicit CollectLock(FileBlobStore& store);
    ~CollectLock();
    CollectLock(const CollectLock&) = delete;
    CollectLock& operator=(const CollectLock&) = delete;

   private:
    FileBlobStore& store_;
    std::lock_guard<std::mutex> in_process_;
  };

  std::string root_;
  std::atomic<int64_t> stored_bytes_{0};
  std::mutex collect_mutex_;
  int collect_lock_fd_ = -1;
};

}  // namespace scanrig::service
