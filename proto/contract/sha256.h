#pragma once
// SHA-256 (OpenSSL) for blob digests and request fingerprints.
//
//   Sha256 hash;
//   hash.update(chunk1); hash.update(chunk2);
//   BlobDigest digest = hash.finish();
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "proto/contract/ids.h"

namespace scanrig::service {

/// Incremental SHA-256. Not thread-safe; one per stream.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(std::string_view bytes);
  /// The digest of everything passed to update(); the object must not be used afterwards.
  BlobDigest finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

BlobDigest sha256_of(std::string_view bytes);
/// The digest of a file's content, read in 1 MiB pieces.
StatusOr<BlobDigest> sha256_of_file(const std::string& path);

}  // namespace scanrig::service
