#pragma once
// The gRPC adapters of the front end: thin handlers over JobQueue, BlobStore and the
// Authenticator. Internal to server/ (it includes generated gRPC headers): front_end.cpp,
// services.cpp and job_streams.cpp include it.
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <initializer_list>
#include <memory>

#include "proto/contract/job_contract.h"
#include "scanrig/v1/job_service.grpc.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "server/blob_store.h"
#include "server/clock.h"
#include "server/config.h"
#include "server/front_end_metrics.h"
#include "server/idle_cutter.h"
#include "server/job_queue.h"
#include "server/limits.h"
#include "server/storage_budget.h"
#include "server/upload_sessions.h"

namespace scanrig::service {

class WatchHub;

/// Everything a handler needs; owned by the FrontEnd, outlives the services.
struct ServiceDeps {
  JobQueue& queue;
  BlobStore& blobs;
  const Authenticator& auth;
  const ServerConfig& config;
  StreamSlots& uploads;
  StreamSlots& watches;
  StreamSlots& downloads;
  StorageBudget& storage;
  IdleCutter& cutter;
  WatchHub& watch_hub;
  UploadSessions& upload_sessions;
  std::atomic<bool>& draining;
  FrontEndMetrics& metrics;
  JobStore& store;     ///< an operator's erasure of a tenant's files (server/retention.h)
  const Clock& clock;  ///< the front end's, as the queue's and the storage sweep's
};

std::unique_ptr<scanrig::v1::JobService::Service> make_job_service(ServiceDeps deps);
std::unique_ptr<scanrig::v1::WorkerService::Service> make_worker_service(ServiceDeps deps);

/// Record -> wire.
void to_proto(const JobRecord& job, scanrig::v1::Job* out);
void to_proto(const UploadInfo& upload, scanrig::v1::Upload* out);

grpc::Status to_grpc(const Status& s);

/// The caller's principal, if its token is valid and its role is one of `allowed`.
StatusOr<Principal> authorize(const grpc::ServerContextBase* ctx, const Authenticator& auth,
                              std::initializer_list<Role> allowed);
/// The same from the value of an `authorization` header ("Bearer <token>"), for HTTP.
StatusOr<Principal> authorize(std::string_view authorization, const Authenticator& auth,
                              std::initializer_list<Role> allowed);

}  // namespace scanrig::service
