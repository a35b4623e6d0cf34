#pragma once
// The client-facing streams of the JobService as gRPC callback reactors: WatchJob, SubmitJob
// and GetArtifact. None of them holds a thread while it waits for the client or for a job to
// change, so open streams cost memory, not the server's thread pool; each kind is capped per
// tenant (ServiceLimits). Internal to server/: only services.cpp includes it.
//
//   WatchHub hub(queue);                       // one thread polls every open watch
//   ... in a WithCallbackMethod_WatchJob service:
//   return start_watch(deps, ctx, request);    // the reactor deletes itself when done
#include <grpcpp/grpcpp.h>

#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "scanrig/v1/job_service.grpc.pb.h"
#include "server/services.h"

namespace scanrig::service {

/// Wakes open WatchJob streams when the queue changes (or every `tick`), so the streams
/// themselves never block. Stop it after the gRPC server has shut down.
class WatchHub {
 public:
  struct Watch;  ///< one open stream's state, shared by the hub and its reactor

  explicit WatchHub(JobQueue& queue,
                    std::chrono::milliseconds tick = std::chrono::milliseconds(250));
  ~WatchHub();
  WatchHub(const WatchHub&) = delete;
  WatchHub& operator=(const WatchHub&) = delete;

  void add(const std::shared_ptr<Watch>& watch);
  void remove(const std::shared_ptr<Watch>& watch);
  size_t open() const;

 private:
  void loop();
  JobQueue& queue_;
  std::chrono::milliseconds tick_;
  mutable std::mutex mutex_;
  std::set<std::shared_ptr<Watch>> watches_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

grpc::ServerWriteReactor<scanrig::v1::Job>* start_watch(const ServiceDeps& deps,
                                                        grpc::CallbackServerContext* ctx,
                                                        const scanrig::v1::WatchJobRequest* req);
grpc::ServerReadReactor<scanrig::v1::SubmitJobRequest>* start_submit(
    const ServiceDeps& deps, grpc::CallbackServerContext* ctx,
    scanrig::v1::SubmitJobResponse* response);
grpc::ServerWriteReactor<scanrig::v1::GetArtifactResponse>* start_download(
    const ServiceDeps& deps, grpc::CallbackServerContext* ctx,
    const scanrig::v1::GetArtifactRequest* req);

}  // namespace scanrig::service
