#pragma once
// The gRPC adapters of the front end: thin handlers over JobQueue, BlobStore and the
// Authenticator. Internal to server/ (it includes generated gRPC headers): only front_end.cpp
// includes it.
#include <atomic>
#include <memory>

#include "scanrig/v1/job_service.grpc.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "server/blob_store.h"
#include "server/config.h"
#include "server/job_queue.h"
#include "server/limits.h"

namespace scanrig::service {

/// Everything a handler needs; owned by the FrontEnd, outlives the services.
struct ServiceDeps {
  JobQueue& queue;
  BlobStore& blobs;
  const Authenticator& auth;
  const ServerConfig& config;
  UploadSlots& uploads;
  std::atomic<bool>& draining;
};

std::unique_ptr<scanrig::v1::JobService::Service> make_job_service(ServiceDeps deps);
std::unique_ptr<scanrig::v1::WorkerService::Service> make_worker_service(ServiceDeps deps);

/// Record -> wire.
void to_proto(const JobRecord& job, scanrig::v1::Job* out);

}  // namespace scanrig::service
