#pragma once
// Strong identifier types of the service (as Draco does with its index types): a JobId cannot
// be passed where a LeaseToken is expected, even though both are strings on the wire.
//
//   JobId id = JobId::generate();            // "j-" + 24 random hex digits
//   LeaseToken token = LeaseToken::generate();
//   if (job.lease_token != token) return lease_lost();
#include <compare>
#include <cstddef>
#include <string>
#include <utility>

namespace scanrig::service {

/// `bytes` random bytes from the OS (getrandom), as lowercase hex.
std::string random_hex(size_t bytes);

template <typename Tag>
class StrongId {
 public:
  StrongId() = default;
  explicit StrongId(std::string value) : value_(std::move(value)) {}

  const std::string& value() const { return value_; }
  bool empty() const { return value_.empty(); }

  friend bool operator==(const StrongId&, const StrongId&) = default;
  friend auto operator<=>(const StrongId&, const StrongId&) = default;

 private:
  std::string value_;
};

struct JobIdTag {};
struct LeaseTokenTag {};
struct BlobDigestTag {};
struct TenantIdTag {};
struct WorkerIdTag {};
struct UploadIdTag {};

/// A job's id: "j-" + 24 hex digits (96 random bits), unguessable so ids do not leak counts.
struct JobId : StrongId<JobIdTag> {
  using StrongId::StrongId;
  static JobId generate() { return JobId("j-" + random_hex(12)); }
};
/// The fencing token of one lease (one attempt): 128 random bits in hex.
struct LeaseToken : StrongId<LeaseTokenTag> {
  using StrongId::StrongId;
  static LeaseToken generate() { return LeaseToken(random_hex(16)); }
};
/// SHA-256 of a blob's content, 64 lowercase hex digits.
struct BlobDigest : StrongId<BlobDigestTag> {
  using StrongId::StrongId;
  /// True for exactly 64 lowercase hex digits.
  bool well_formed() const;
};
/// A resumable upload session: "u-" + 32 hex digits (128 random bits), unguessable because
/// whoever holds it may append to the upload (with the tenant's token).
struct UploadId : StrongId<UploadIdTag> {
  using StrongId::StrongId;
  static UploadId generate() { return UploadId("u-" + random_hex(16)); }
};
/// The tenant a token belongs to; jobs are visible only to their tenant (and operators).
struct TenantId : StrongId<TenantIdTag> {
  using StrongId::StrongId;
};
/// A worker's self-chosen name ("host:pid"), for logs and lease records.
struct WorkerId : StrongId<WorkerIdTag> {
  using StrongId::StrongId;
};

}  // namespace scanrig::service
