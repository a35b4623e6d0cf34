#include "server/blob_store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "proto/contract/sha256.h"

namespace scanrig::service {
namespace fs = std::filesystem;
namespace {

std::string errno_text() { return std::strerror(errno); }

// Out of disk or past the process's file size limit (RLIMIT_FSIZE; the front end ignores
// SIGXFSZ so that the write fails instead of killing it).
Status full_error(int err) {
  return absl::ResourceExhaustedError(err == EFBIG
                                          ? "the blob store cannot grow: file size limit reached"
                                          : "the blob store's disk is full");
}

Status fsync_dir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return absl::InternalError("cannot open folder " + dir + ": " + errno_text());
  const int rc = fsync(fd);
  close(fd);
  if (rc != 0) return absl::InternalError("fsync of folder " + dir + ": " + errno_text());
  return absl::OkStatus();
}

}  // namespace

Status check_blob_append(int64_t written, size_t more, int64_t declared_size) {
  if (written + static_cast<int64_t>(more) > declared_size) {
    return absl::ResourceExhaustedError("upload is larger than its declared size of " +
                                        std::to_string(declared_size) + " bytes");
  }
  return absl::OkStatus();
}

Status check_blob_commit(int64_t written, int64_t declared_size, const BlobDigest& actual,
                         const BlobDigest& declared) {
  if (written != declared_size) {
    return absl::InvalidArgumentError("upload ended after " + std::to_string(written) +
                                      " bytes, but " + std::to_string(declared_size) +
                                      " were declared");
  }
  if (actual != declared) {
    return absl::InvalidArgumentError("content SHA-256 is " + actual.value() +
                                      " but the declared one is " + declared.value());
  }
  return absl::OkStatus();
}

// Outside the anonymous namespace: FileBlobStore names it its friend.
class FileBlobWriter final : public BlobWriter {
 public:
  FileBlobWriter(FileBlobStore& store, std::string temp_path, int fd, int64_t expected_size)
      : store_(store), temp_path_(std::move(temp_path)), fd_(fd), expected_size_(expected_size) {}
  ~FileBlobWriter() override {
    if (fd_ >= 0) close(fd_);
    if (!committed_) ::unlink(temp_path_.c_str());
  }

  Status append(std::string_view bytes) override {
    if (committed_ || fd_ < 0) return absl::FailedPreconditionError("blob writer is closed");
    SCANRIG_RETURN_IF_ERROR(check_blob_append(written_, bytes.size(), expected_size_));
    hash_.update(bytes);
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        if (errno == ENOSPC || errno == EFBIG) return full_error(errno);
        return absl::InternalError("writing " + temp_path_ + ": " + errno_text());
      }
      done += static_cast<size_t>(n);
    }
    written_ += static_cast<int64_t>(bytes.size());
    return absl::OkStatus();
  }

  StatusOr<BlobWriteResult> commit(const BlobDigest& expected) override {
    if (committed_ || fd_ < 0) return absl::FailedPreconditionError("blob writer is closed");
    const BlobDigest actual = hash_.finish();
    SCANRIG_RETURN_IF_ERROR(check_blob_commit(written_, expected_size_, actual, expected));
    if (fsync(fd_) != 0) return absl::InternalError("fsync " + temp_path_ + ": " + errno_text());
    close(fd_);
    fd_ = -1;
    BlobWriteResult result{actual, written_, false};
    const std::string final_path = store_.path_of(actual);
    // Under the collector's lock: a blob it has judged unreferenced and old is either gone
    // before this looks, or re-dated by this before it deletes (FileBlobStore::collect).
    FileBlobStore::CollectLock lock(store_);
    if (store_.contains(actual)) {
      // Re-dated: the job about to name it is not yet in the store the collector reads.
      if (::utimensat(AT_FDCWD, final_path.c_str(), nullptr, 0) == 0) {
        result.already_stored = true;
        return result;  // the destructor removes the temporary file
      }
    }
    const std::string dir = fs::path(final_path).parent_path().string();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return absl::InternalError("cannot create " + dir + ": " + ec.message());
    if (::rename(temp_path_.c_str(), final_path.c_str()) != 0) {
      return absl::InternalError("rename to " + final_path + ": " + errno_text());
    }
    committed_ = true;
    store_.stored_bytes_ += written_;
    SCANRIG_RETURN_IF_ERROR(fsync_dir(dir));
    return result;
  }

  int64_t bytes_written() const override { return written_; }

 private:
  FileBlobStore& store_;
  std::string temp_path_;
  int fd_;
  int64_t expected_size_;
  int64_t written_ = 0;
  bool committed_ = false;
  Sha256 hash_;
};

namespace {

class FileBlobReader final : public BlobReader {
 public:
  explicit FileBlobReader(int fd) : fd_(fd) {}
  ~FileBlobReader() override { close(fd_); }
  StatusOr<std::string> read(size_t max_bytes) override {
    std::string out(max_bytes, '\0');
    while (true) {
      const ssize_t n = ::read(fd_, out.data(), max_bytes);
      if (n < 0) {
        if (errno == EINTR) continue;
        return absl::InternalError("reading blob: " + errno_text());
      }
      out.resize(static_cast<size_t>(n));
      return out;
    }
  }
  Status seek(int64_t offset) override {
    if (::lseek(fd_, offset, SEEK_SET) < 0) {
      return absl::OutOfRangeError("cannot seek blob to " + std::to_string(offset));
    }
    return absl::OkStatus();
  }

 private:
  int fd_;
};

}  // namespace

FileBlobStore::FileBlobStore(std::string root) : root_(std::move(root)) {}

FileBlobStore::~FileBlobStore() {
  if (collect_lock_fd_ >= 0) close(collect_lock_fd_);
}

FileBlobStore::CollectLock::CollectLock(FileBlobStore& store)
    : store_(store), in_process_(store.collect_mutex_) {
  if (store_.collect_lock_fd_ >= 0) flock(store_.collect_lock_fd_, LOCK_EX);
}

FileBlobStore::CollectLock::~CollectLock() {
  if (store_.collect_lock_fd_ >= 0) flock(store_.collect_lock_fd_, LOCK_UN);
}

Status FileBlobStore::init(int64_t shared_stale_ms) {
  std::error_code ec;
  fs::create_directories(root_ + "/sha256", ec);
  if (!ec) fs::create_directories(root_ + "/tmp", ec);
  if (ec)
    return absl::FailedPreconditionError("cannot create blob store " + root_ + ": " + ec.message());
  const auto stale_before =
      fs::file_time_type::clock::now() - std::chrono::milliseconds(shared_stale_ms);
  for (const auto& entry : fs::directory_iterator(root_ + "/tmp", ec)) {
    if (shared_stale_ms == 0 || entry.last_write_time(ec) < stale_before) {
      fs::remove(entry.path(), ec);
    }
  }
  if (collect_lock_fd_ < 0) {
    const std::string lock = root_ + "/collect.lock";
    collect_lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (collect_lock_fd_ < 0) return absl::FailedPreconditionError("cannot create " + lock);
  }
  int64_t bytes = 0;
  for (const auto& e : fs::recursive_directory_iterator(root_ + "/sha256", ec)) {
    if (e.is_regular_file(ec)) bytes += static_cast<int64_t>(e.file_size(ec));
  }
  stored_bytes_ = bytes;
  return absl::OkStatus();
}

StatusOr<std::unique_ptr<BlobWriter>> FileBlobStore::begin_write(int64_t expected_size) {
  if (expected_size < 0) return absl::InvalidArgumentError("negative blob size");
  std::string path = root_ + "/tmp/upload-" + random_hex(8);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return absl::InternalError("cannot create " + path + ": " + errno_text());
  // The whole declared size reserved up front: a full disk or the file size limit refuses the
  // upload before a byte of it is taken, not half-way. The writes then fill the reserved
  // length from the start; the commit checks that all of it was written. A file system
  // without fallocate is written as it comes.
  if (expected_size > 0 && ::fallocate(fd, 0, 0, expected_size) != 0 &&
      (errno == ENOSPC || errno == EFBIG)) {
    const int err = errno;
    close(fd);
    ::unlink(path.c_str());
    return full_error(err);
  }
  return std::unique_ptr<BlobWriter>(
      std::make_unique<FileBlobWriter>(*this, std::move(path), fd, expected_size));
}

StatusOr<BlobWriteResult> BlobStore::put(std::string_view bytes) {
  SCANRIG_ASSIGN_OR_RETURN(auto writer, begin_write(static_cast<int64_t>(bytes.size())));
  SCANRIG_RETURN_IF_ERROR(writer->append(bytes));
  return writer->commit(sha256_of(bytes));
}

std::string FileBlobStore::path_of(const BlobDigest& digest) const {
  const std::string& d = digest.value();
  return root_ + "/sha256/" + (d.size() >= 2 ? d.substr(0, 2) : std::string("__")) + "/" + d;
}

bool FileBlobStore::contains(const BlobDigest& digest) const {
  if (!digest.well_formed()) return false;
  std::error_code ec;
  return fs::is_regular_file(path_of(digest), ec);
}

StatusOr<int64_t> FileBlobStore::size_of(const BlobDigest& digest) const {
  if (!digest.well_formed()) return absl::InvalidArgumentError("malformed digest");
  std::error_code ec;
  const auto size = fs::file_size(path_of(digest), ec);
  if (ec) return absl::NotFoundError("blob " + digest.value() + " is not stored");
  return static_cast<int64_t>(size);
}

StatusOr<std::unique_ptr<BlobReader>> FileBlobStore::open(const BlobDigest& digest) const {
  if (!digest.well_formed()) return absl::InvalidArgumentError("malformed digest");
  const int fd = ::open(path_of(digest).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::NotFoundError("blob " + digest.value() + " is not stored");
  return std::unique_ptr<BlobReader>(std::make_unique<FileBlobReader>(fd));
}

StatusOr<CollectReport> FileBlobStore::collect(const std::unordered_set<std::string>& keep,
                                               int64_t untouched_since_ms) {
  CollectReport report;
  std::error_code ec;
  std::vector<fs::path> candidates;
  for (const auto& e : fs::recursive_directory_iterator(root_ + "/sha256", ec)) {
    if (!e.is_regular_file(ec)) continue;
    ++report.examined;
    if (keep.count(e.path().filename().string()) == 0) candidates.push_back(e.path());
  }
  if (ec) return absl::InternalError("cannot list " + root_ + "/sha256: " + ec.message());
  for (const fs::path& path : candidates) {
    CollectLock lock(*this);
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) continue;
    const int64_t written_ms =
        int64_t{st.st_mtim.tv_sec} * 1000 + int64_t{st.st_mtim.tv_nsec} / 1'000'000;
    if (written_ms >= untouched_since_ms) {
      ++report.spared_recent;
      continue;
    }
    if (::unlink(path.c_str()) != 0) continue;
    ++report.deleted;
    report.bytes_freed += static_cast<int64_t>(st.st_size);
    stored_bytes_ -= static_cast<int64_t>(st.st_size);
  }
  return report;
}

int64_t FileBlobStore::count_blobs() const {
  int64_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(root_ + "/sha256", ec)) {
    if (e.is_regular_file()) ++n;
  }
  return n;
}

int64_t FileBlobStore::count_temporary() const {
  int64_t n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root_ + "/tmp", ec)) {
    (void)e;
    ++n;
  }
  return n;
}

}  // namespace scanrig::service
