#pragma once
// Content-addressed files: a blob's name is the SHA-256 of its bytes. Writes go to a temporary
// file, are fsynced, verified against the declared digest and size, renamed into place and the
// folder is fsynced, so a blob that exists is complete and correct even after a crash, and a
// crash mid-upload leaves only a temporary file (removed at the next start).
//
//   BlobStore blobs("/var/lib/scanrig/blobs");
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

class BlobStore {
 public:
  explicit BlobStore(std::string root);
  ~BlobStore();
  BlobStore(const BlobStore&) = delete;
  BlobStore& operator=(const BlobStore&) = delete;

  /// Creates the folders and deletes temporary files a crash left behind: all of them, or,
  /// in a folder other front ends share (their uploads in progress are there too), those
  /// last written more than `shared_stale_ms` ago.
  Status init(int64_t shared_stale_ms = 0);
  /// A writer for a blob of exactly `expected_size` bytes, whose disk space is reserved now:
  /// ResourceExhausted if the disk or the file size limit cannot hold it.
  StatusOr<std::unique_ptr<BlobWriter>> begin_write(int64_t expected_size);
  /// Stores `bytes` (small blobs, tests).
  StatusOr<BlobWriteResult> put(std::string_view bytes);
  bool contains(const BlobDigest& digest) const;
  StatusOr<int64_t> size_of(const BlobDigest& digest) const;
  StatusOr<std::unique_ptr<BlobReader>> open(const BlobDigest& digest) const;
  /// The file holding a blob (it may not exist).
  std::string path_of(const BlobDigest& digest) const;
  /// Number of stored blobs and of temporary files (tests: "nothing was stored").
  int64_t count_blobs() const;
  int64_t count_temporary() const;

  /// Bytes of the stored blobs: counted by init(), kept up to date by commits and collect().
  int64_t stored_bytes() const { return stored_bytes_.load(); }
  /// Deletes every blob whose digest is not in `keep` and whose file was last written or
  /// re-committed before `untouched_since_ms` (Unix time, ms). `keep` must have been read
  /// from the job store after that moment, so that a blob committed for a job the list does
  /// not show yet is too recent to go.
  StatusOr<CollectReport> collect(const std::unordered_set<std::string>& keep,
                                  int64_t untouched_since_ms);

  const std::string& root() const { return root_; }

 private:
  friend class FileBlobWriter;
  // Held by a commit's look-then-rename and by a collection's stat-then-unlink: in this
  // process (the mutex) and across the front ends that share the folder (flock on
  // root/collect.lock).
  class CollectLock {
   public:
    explicit CollectLock(BlobStore& store);
    ~CollectLock();
    CollectLock(const CollectLock&) = delete;
    CollectLock& operator=(const CollectLock&) = delete;

   private:
    BlobStore& store_;
    std::lock_guard<std::mutex> in_process_;
  };

  std::string root_;
  std::atomic<int64_t> stored_bytes_{0};
  std::mutex collect_mutex_;
  int collect_lock_fd_ = -1;
};

}  // namespace scanrig::service
