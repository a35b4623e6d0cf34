#pragma once
// The service benchmarks' client side (service_bench, queue_bench): bearer tokens of the
// in-process front end's config, a SubmitJob upload, percentiles, scan-like bytes.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "proto/contract/sha256.h"
#include "scanrig/v1/job_service.grpc.pb.h"

namespace scanrig::bench {

inline constexpr const char* kClient = "bench-client-token-0001";
inline constexpr const char* kWorker = "bench-worker-token-0001";
inline const std::string kLandmarks = R"({"points": {"l_elbow": [0, 1, 0]}})";

using Steady = std::chrono::steady_clock;

inline double ms_since(Steady::time_point t) {
  return std::chrono::duration<double, std::milli>(Steady::now() - t).count();
}

inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

inline void prepare(grpc::ClientContext& ctx, const char* token, int seconds = 60) {
  ctx.AddMetadata("authorization", std::string("Bearer ") + token);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
}

/// Uploads `scan` in 1 MiB chunks as a SubmitJob of the mannequin template.
inline grpc::Status submit(scanrig::v1::JobService::Stub& stub, const std::string& scan,
                           const std::string& key, scanrig::v1::SubmitJobResponse* out) {
  grpc::ClientContext ctx;
  prepare(ctx, kClient, 300);
  auto writer = stub.SubmitJob(&ctx, out);
  scanrig::v1::SubmitJobRequest msg;
  auto* h = msg.mutable_header();
  h->set_landmarks_json(kLandmarks);
  h->set_template_name("mannequin");
  h->set_scan_size(static_cast<int64_t>(scan.size()));
  h->set_scan_sha256(scanrig::service::sha256_of(scan).value());
  h->set_idempotency_key(key);
  writer->Write(msg);
  for (size_t off = 0; off < scan.size(); off += 1 << 20) {
    msg.Clear();
    msg.set_chunk(scan.substr(off, 1 << 20));
    if (!writer->Write(msg)) break;
  }
  writer->WritesDone();
  return writer->Finish();
}

/// Random bytes behind a Draco-like magic.
inline std::string random_scan(size_t bytes, std::mt19937_64& rng) {
  std::string s(bytes, '\0');
  for (size_t i = 0; i + 8 <= bytes; i += 8) {
    const uint64_t r = rng();
    std::memcpy(&s[i], &r, 8);
  }
  std::memcpy(s.data(), "DRACO", 5);
  return s;
}

}  // namespace scanrig::bench
