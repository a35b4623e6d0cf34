#pragma once
// The front end's HTTP/JSON API (docs/http_api.md), for web portals: resumable uploads, jobs,
// Server-Sent Events and artifact downloads with Range. Thin handlers over the same JobQueue,
// UploadSessions, BlobStore, Authenticator, limits and per-tenant stream caps as the gRPC
// services (server/services.h), so every rule (tokens, roles, tenant isolation, quotas) has
// one implementation; bodies are the proto messages in their JSON mapping.
//
//   HttpGateway gateway(deps, HttpServerSettings{.listen = config.http_listen});
//   SCANRIG_RETURN_IF_ERROR(gateway.start());
//   std::string where = gateway.address();
//   ...
//   gateway.stop();   // before the queue shuts down: event streams end, handlers return
//
// Event streams and downloads hold a request thread each while open: besides the tenant's
// watch and download caps (the same slots gRPC's WatchJob and GetArtifact take), they are
// capped at half the threads in all, so that plain calls always find a thread.
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"

namespace scanrig::service {

struct ServiceDeps;
struct HttpServerSettings;
struct HttpRoute;

class HttpGateway {
 public:
  HttpGateway(const ServiceDeps& deps, const HttpServerSettings& settings);
  ~HttpGateway();
  HttpGateway(const HttpGateway&) = delete;
  HttpGateway& operator=(const HttpGateway&) = delete;

  Status start();
  void stop();
  const std::string& address() const;
  /// What the gateway answers (GET /v1/routes serves the same list).
  const std::vector<HttpRoute>& routes() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanrig::service
