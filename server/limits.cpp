#include "server/limits.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "pipeline/settings.h"

namespace scanrig::service {

Status ServiceLimits::validate() const {
  if (max_scan_bytes <= 0) return absl::InvalidArgumentError("max_scan_bytes must be positive");
  if (max_landmarks <= 0) return absl::InvalidArgumentError("max_landmarks must be positive");
  if (max_concurrent_uploads_per_tenant <= 0) {
    return absl::InvalidArgumentError("max_concurrent_uploads_per_tenant must be positive");
  }
  if (max_chunk_bytes <= 0) return absl::InvalidArgumentError("max_chunk_bytes must be positive");
  if (max_watch_streams_per_tenant <= 0) {
    return absl::InvalidArgumentError("max_watch_streams_per_tenant must be positive");
  }
  if (max_download_streams_per_tenant <= 0) {
    return absl::InvalidArgumentError("max_download_streams_per_tenant must be positive");
  }
  if (upload_session_idle_ms <= 0) {
    return absl::InvalidArgumentError("upload_session_idle_ms must be positive");
  }
  if (upload_idle_timeout_ms <= 0) {
    return absl::InvalidArgumentError("upload_idle_timeout_ms must be positive");
  }
  if (max_watch_ms <= 0) return absl::InvalidArgumentError("max_watch_ms must be positive");
  if (max_stored_bytes < 0 || max_stored_bytes_per_tenant < 0) {
    return absl::InvalidArgumentError(
        "max_stored_bytes and max_stored_bytes_per_tenant must be >= 0 (0: no cap)");
  }
  return absl::OkStatus();
}

Status check_submit(const SubmitSpec& spec, const ServiceLimits& limits,
                    const std::vector<std::string>& templates) {
  if (std::find(templates.begin(), templates.end(), spec.template_name) == templates.end()) {
    std::string known;
    for (const auto& t : templates) known += (known.empty() ? "" : ", ") + t;
    return absl::InvalidArgumentError("template_name '" + spec.template_name.substr(0, 64) +
                                      "' is not one of: " + known);
  }
  if (spec.scan_size <= 0) {
    return absl::InvalidArgumentError("scan_size must be positive (the scan's byte count)");
  }
  if (spec.scan_size > limits.max_scan_bytes) {
    return absl::ResourceExhaustedError("scan_size " + std::to_string(spec.scan_size) +
                                        " bytes exceeds the limit of " +
                                        std::to_string(limits.max_scan_bytes) +
                                        " bytes (limits.max_scan_bytes); nothing was stored");
  }
  if (!spec.scan_digest.well_formed()) {
    return absl::InvalidArgumentError("scan_sha256 must be 64 lowercase hex digits");
  }
  if (spec.idempotency_key.size() > 128) {
    return absl::InvalidArgumentError("idempotency_key is longer than 128 characters");
  }
  if (static_cast<int64_t>(spec.settings_json.size()) > limits.max_settings_bytes) {
    return absl::ResourceExhaustedError("settings_json exceeds " +
                                        std::to_string(limits.max_settings_bytes) + " bytes");
  }
  if (!spec.settings_json.empty()) {
    // The pipeline's own parser and validation, so a typo is refused here, before the upload
    // and the lease, with the message `scanrig run --settings` gives for the same file.
    PipelineSettings settings;
    if (Status s = apply_settings_json(spec.settings_json, &settings); !s.ok()) {
      return absl::InvalidArgumentError(s.message());
    }
  }
  if (static_cast<int64_t>(spec.landmarks_json.size()) > limits.max_landmarks_bytes) {
    return absl::ResourceExhaustedError("landmarks_json exceeds " +
                                        std::to_string(limits.max_landmarks_bytes) + " bytes");
  }
  nlohmann::json landmarks;
  try {
    landmarks = nlohmann::json::parse(spec.landmarks_json);
  } catch (const nlohmann::json::parse_error& e) {
    // NaN and Infinity are the usual culprits: they are not JSON numbers.
    return absl::InvalidArgumentError("landmarks_json is not valid JSON (at byte " +
                                      std::to_string(e.byte) +
                                      "; NaN and Infinity are not JSON numbers)");
  } catch (const nlohmann::json::exception&) {
    // The parser's other refusal is a number too large for a double (out_of_range 406, such as
    // 1E999): still the client's bytes, so still InvalidArgument, never an escaped exception.
    return absl::InvalidArgumentError(
        "landmarks_json is not valid JSON (a number does not fit in a double)");
  }
  if (!landmarks.is_object()) {
    return absl::InvalidArgumentError("landmarks_json must be a JSON object, not " +
                                      std::string(landmarks.type_name()));
  }
  size_t count = 0;
  for (const char* group : {"points", "rays"}) {
    if (!landmarks.contains(group)) continue;
    if (!landmarks[group].is_object()) {
      return absl::InvalidArgumentError(std::string("landmarks_json: '") + group +
                                        "' must be an object of name -> value");
    }
    count += landmarks[group].size();
  }
  if (count == 0) return absl::InvalidArgumentError("landmarks_json has no points or rays");
  if (count > static_cast<size_t>(limits.max_landmarks)) {
    return absl::ResourceExhaustedError("landmarks_json has " + std::to_string(count) +
                                        " landmarks; the limit is " +
                                        std::to_string(limits.max_landmarks));
  }
  return absl::OkStatus();
}

StatusOr<StreamSlots::Slot> StreamSlots::acquire(const TenantId& tenant) {
  std::lock_guard lock(mutex_);
  int& n = open_[tenant];
  if (n >= per_tenant_) {
    return absl::ResourceExhaustedError("tenant " + tenant.value() + " already has " +
                                        std::to_string(n) + " " + kind_ +
                                        " open (the limit); retry later");
  }
  ++n;
  return Slot(this, tenant);
}

int StreamSlots::in_use(const TenantId& tenant) const {
  std::lock_guard lock(mutex_);
  auto it = open_.find(tenant);
  return it == open_.end() ? 0 : it->second;
}

void StreamSlots::release(const TenantId& tenant) {
  std::lock_guard lock(mutex_);
  if (--open_[tenant] <= 0) open_.erase(tenant);
}

}  // namespace scanrig::service
