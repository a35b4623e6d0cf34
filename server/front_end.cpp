#include "server/front_end.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <spdlog/spdlog.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "server/blob_store.h"
#include "server/services.h"
#include "server/sqlite_job_store.h"

namespace scanrig::service {
namespace fs = std::filesystem;

namespace {

StatusOr<std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials(const ServerConfig& c) {
  if (c.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options;
  SCANRIG_ASSIGN_OR_RETURN(std::string cert, read_file(c.tls_cert_file));
  SCANRIG_ASSIGN_OR_RETURN(std::string key, read_file(c.tls_key_file));
  options.pem_key_cert_pairs.push_back({key, cert});
  if (!c.tls_client_ca_file.empty()) {
    SCANRIG_ASSIGN_OR_RETURN(options.pem_root_certs, read_file(c.tls_client_ca_file));
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace

struct FrontEnd::Impl {
  ServerConfig config;
  SqliteJobStore store;
  SystemClock clock;
  std::unique_ptr<BlobStore> blobs;
  std::unique_ptr<JobQueue> queue;
  std::unique_ptr<Authenticator> auth;
  std::unique_ptr<UploadSlots> uploads;
  std::atomic<bool> draining{false};
  std::unique_ptr<scanrig::v1::JobService::Service> job_service;
  std::unique_ptr<scanrig::v1::WorkerService::Service> worker_service;
  std::unique_ptr<grpc::Server> server;
  std::string address;
  std::thread sweeper;

  std::mutex mutex;
  std::condition_variable cv;
  bool stopped = false;
  bool stop_sweeper = false;

  void sweep_loop() {
    std::unique_lock lock(mutex);
    while (!stop_sweeper) {
      cv.wait_for(lock, std::chrono::milliseconds(config.queue.sweep_interval_ms));
      if (stop_sweeper) break;
      lock.unlock();
      auto n = queue->sweep_expired();
      if (!n.ok()) {
        spdlog::error("lease sweep failed: {}", std::string(n.status().message()));
      } else if (*n > 0) {
        spdlog::info("lease sweep: {} expired lease(s) ended", *n);
      }
      lock.lock();
    }
  }
};

FrontEnd::FrontEnd(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

FrontEnd::~FrontEnd() { drain(); }

StatusOr<std::unique_ptr<FrontEnd>> FrontEnd::start(const ServerConfig& config) {
  SCANRIG_RETURN_IF_ERROR(config.validate());
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.config = config;
  std::error_code ec;
  fs::create_directories(config.data_dir, ec);
  if (ec) {
    return absl::FailedPreconditionError("cannot create data_dir " + config.data_dir + ": " +
                                         ec.message());
  }
  SCANRIG_RETURN_IF_ERROR(m.store.open((fs::path(config.data_dir) / "jobs.db").string()));
  m.blobs = std::make_unique<BlobStore>((fs::path(config.data_dir) / "blobs").string());
  SCANRIG_RETURN_IF_ERROR(m.blobs->init());
  m.queue = std::make_unique<JobQueue>(m.store, m.clock, config.queue);
  m.auth = std::make_unique<Authenticator>(config.tokens);
  m.uploads = std::make_unique<UploadSlots>(config.limits.max_concurrent_uploads_per_tenant);
  ServiceDeps deps{*m.queue, *m.blobs, *m.auth, m.config, *m.uploads, m.draining};
  m.job_service = make_job_service(deps);
  m.worker_service = make_worker_service(deps);

  SCANRIG_ASSIGN_OR_RETURN(auto creds, credentials(config));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(config.listen, creds, &port);
  builder.RegisterService(m.job_service.get());
  builder.RegisterService(m.worker_service.get());
  // Explicit limits (reliability 2.9): 1 MiB chunks + framing fit in 4 MiB messages.
  builder.SetMaxReceiveMessageSize(4 << 20);
  builder.SetMaxSendMessageSize(4 << 20);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, 64);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, 10 * 60 * 1000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10'000);
  grpc::ResourceQuota quota("scanrig-front-end");
  quota.SetMaxThreads(256);
  builder.SetResourceQuota(quota);
  m.server = builder.BuildAndStart();
  if (!m.server || port == 0) {
    return absl::UnavailableError("cannot listen on " + config.listen +
                                  " (address in use or invalid)");
  }
  const std::string host = config.listen.substr(0, config.listen.rfind(':'));
  m.address = host + ":" + std::to_string(port);
  m.server->GetHealthCheckService()->SetServingStatus(true);
  m.sweeper = std::thread([&m] { m.sweep_loop(); });
  {
    const std::string addr_file = (fs::path(config.data_dir) / "server.addr").string();
    const std::string tmp = addr_file + ".tmp";
    std::ofstream(tmp) << m.address << "\n";
    fs::rename(tmp, addr_file, ec);
  }
  spdlog::info("front end listening on {} ({}), data in {}", m.address,
               config.tls_cert_file.empty() ? "plaintext" : "TLS", config.data_dir);
  return std::unique_ptr<FrontEnd>(new FrontEnd(std::move(impl)));
}

const std::string& FrontEnd::address() const { return impl_->address; }

void FrontEnd::drain() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (m.stopped || m.draining.exchange(true)) return;
  }
  spdlog::info("draining: NOT_SERVING, finishing in-flight calls (grace {} ms)",
               m.config.drain_grace_ms);
  m.server->GetHealthCheckService()->SetServingStatus(false);
  m.queue->shutdown();  // ends lease long-polls and watches at once
  m.server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::milliseconds(m.config.drain_grace_ms));
  {
    std::lock_guard lock(m.mutex);
    m.stop_sweeper = true;
  }
  m.cv.notify_all();
  if (m.sweeper.joinable()) m.sweeper.join();
  {
    std::lock_guard lock(m.mutex);
    m.stopped = true;
  }
  m.cv.notify_all();
  spdlog::info("front end stopped");
}

void FrontEnd::wait() {
  std::unique_lock lock(impl_->mutex);
  impl_->cv.wait(lock, [&] { return impl_->stopped; });
}

}  // namespace scanrig::service
