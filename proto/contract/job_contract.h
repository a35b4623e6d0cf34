#pragma once
// The job's contract between the front end, the worker and the CLI, as plain C++: the
// protocol's constants and the one retry classification. server/, worker/ and client/ all
// depend on this library (scanrig_contract) instead of on each other. The wire form is
// proto/scanrig/v1/*.proto; the typed per-level table is proto/contract/level_report.h.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace scanrig::service {

/// Bytes per streamed chunk of a scan or an artifact, both directions (the protocol's 1 MiB).
inline constexpr size_t kChunkBytes = 1 << 20;
/// Largest artifact a worker may upload.
inline constexpr int64_t kMaxArtifactBytes = 2ll << 30;
/// The template a job uses when its request names none.
inline constexpr std::string_view kDefaultTemplate = "mannequin";

/// Whether a failed attempt with this status code (absl / gRPC name, "INVALID_ARGUMENT") may be
/// retried: codes that mean "the input is bad" are final; the rest (a crash, a lost worker, a
/// full disk) may succeed on another attempt. The worker and the front end both ask this.
bool is_retryable_code(std::string_view code);

}  // namespace scanrig::service
