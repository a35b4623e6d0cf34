#include "server/front_end.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <spdlog/spdlog.h>

#include <condition_variable>
#include <filesystem>
#include <thread>

#include "core/file_io.h"
#include "server/blob_store.h"
#include "server/http/http_server.h"
#include "server/http_gateway.h"
#include "server/job_streams.h"
#include "server/pg_blob_store.h"
#include "server/pg_job_store.h"
#include "server/pg_listener.h"
#include "server/retention.h"
#include "server/services.h"
#include "server/sqlite_job_store.h"
#include "telemetry/metrics_server.h"
#include "telemetry/rpc_metrics.h"

namespace scanrig::service {
namespace fs = std::filesystem;

namespace {

// TLS when the config names a certificate. Client certificates (mTLS) are asked of workers
// only, when the config names a client CA: clients authenticate with their bearer token.
StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials(const ServerConfig& c,
                                                               bool for_workers) {
  if (c.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options;
  SCANRIG_ASSIGN_OR_RETURN(std::string cert, read_file(c.tls_cert_file));
  SCANRIG_ASSIGN_OR_RETURN(std::string key, read_file(c.tls_key_file));
  options.pem_key_cert_pairs.push_back({key, cert});
  if (for_workers && !c.tls_client_ca_file.empty()) {
    SCANRIG_ASSIGN_OR_RETURN(options.pem_root_certs, read_file(c.tls_client_ca_file));
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

// One gRPC server for `service` on `listen`, with the front end's message and stream limits
// and a thread quota of its own.
StatusOr<std::unique_ptr<grpc::Server>> build_server(
    const std::string& listen, const std::shared_ptr<grpc::ServerCredentials>& creds,
    grpc::Service* service, const char* quota_name, telemetry::RpcMetrics& rpc_metrics,
    std::string* bound) {
  grpc::ServerBuilder builder;
  builder.experimental().SetInterceptorCreators(rpc_metrics.interceptor_creators());
  int port = 0;
  builder.AddListeningPort(listen, creds, &port);
  builder.RegisterService(service);
  // 1 MiB chunks + framing fit in 4 MiB messages.
  builder.SetMaxReceiveMessageSize(4 << 20);
  builder.SetMaxSendMessageSize(4 << 20);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, 64);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, 10 * 60 * 1000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10'000);
  // Unary calls and the worker's sync streams take a thread each while they run; the
  // long-lived client streams are callbacks and take none (server/job_streams.h).
  grpc::ResourceQuota quota(quota_name);
  quota.SetMaxThreads(256);
  builder.SetResourceQuota(quota);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return absl::UnavailableError("cannot listen on " + listen + " (address in use or invalid)");
  }
  *bound = listen.substr(0, listen.rfind(':')) + ":" + std::to_string(port);
  return server;
}

// Whole or not at all: the launch script and the tests poll for the file and read it at once.
void write_address(const fs::path& file, const std::string& address) {
  if (Status s = write_file_atomically(file.string(), address + "\n"); !s.ok()) {
    spdlog::warn("{}", std::string(s.message()));
  }
}

}  // namespace

struct FrontEnd::Impl {
  ServerConfig config;
  std::unique_ptr<JobStore> store;  ///< SQLite in data_dir, or PostgreSQL (config.database)
  SystemClock clock;
  std::unique_ptr<BlobStore> blobs;
  std::unique_ptr<JobQueue> queue;
  /// PostgreSQL only: wakes the queue's waiters when another front end queues a job.
  std::unique_ptr<PgListener> listener;
  std::unique_ptr<Authenticator> auth;
  std::unique_ptr<StreamSlots> uploads, watches, downloads;
  std::unique_ptr<StorageBudget> storage;
  std::atomic<bool> draining{false};
  // Declared before the servers that record into them; the metrics server goes first.
  telemetry::MetricsRegistry registry;
  std::unique_ptr<telemetry::RpcMetrics> rpc_metrics;
  std::unique_ptr<FrontEndMetrics> metrics;
  // Declared before the servers: they outlive every call the servers run.
  std::unique_ptr<IdleCutter> cutter;
  std::unique_ptr<WatchHub> watch_hub;
  std::unique_ptr<UploadSessions> upload_sessions;
  std::unique_ptr<scanrig::v1::JobService::Service> job_service;
  std::unique_ptr<scanrig::v1::WorkerService::Service> worker_service;
  std::unique_ptr<grpc::Server> server;         ///< clients: JobService
  std::unique_ptr<grpc::Server> worker_server;  ///< workers: WorkerService, its own threads
  std::unique_ptr<HttpGateway> http;            ///< config.http_listen; null when off
  std::unique_ptr<telemetry::MetricsServer> metrics_server;  ///< /metrics, when configured
  std::string address, worker_address, http_address, metrics_address;
  std::thread sweeper, storage_sweeper, health_checker;
  bool serving = true;  // what grpc.health.v1 says (health_checker only)

  std::mutex mutex;
  std::condition_variable cv;
  bool stopped = false;
  bool stop_sweeper = false;

  // Runs `sweep` every `interval_ms` until drain.
  template <typename F>
  void every(int64_t interval_ms, F sweep) {
    std::unique_lock lock(mutex);
    while (!stop_sweeper) {
      cv.wait_for(lock, std::chrono::milliseconds(interval_ms));
      if (stop_sweeper) break;
      lock.unlock();
      sweep();
      lock.lock();
    }
  }

  void sweep_leases() {
    upload_sessions->sweep_idle();  // frees an abandoned upload's slot, quota and file
    auto n = queue->sweep_expired();
    if (!n.ok()) {
      spdlog::error("lease sweep failed: {}", std::string(n.status().message()));
    } else if (*n > 0) {
      spdlog::info("lease sweep: {} expired lease(s) ended", *n);
    }
  }

  // grpc.health.v1 follows the job store: NOT_SERVING while it does not answer (a database
  // that is down), so that load balancers and probes send calls elsewhere.
  void check_health() {
    const Status ping = store->ping();
    if (ping.ok() == serving || draining.load()) return;
    serving = ping.ok();
    server->GetHealthCheckService()->SetServingStatus(serving);
    worker_server->GetHealthCheckService()->SetServingStatus(serving);
    set_live();
    if (serving) {
      spdlog::info("health: the job store answers again; SERVING");
    } else {
      spdlog::error("health: the job store does not answer ({}); NOT_SERVING",
                    std::string(ping.message()));
    }
  }

  // The liveness service stays SERVING while the process serves, whatever the store does: a
  // liveness probe that followed the store would restart every front end when the database is
  // down, which cures nothing. (SetServingStatus(bool) sets every service; this comes after.)
  void set_live() {
    for (grpc::Server* s : {server.get(), worker_server.get()}) {
      s->GetHealthCheckService()->SetServingStatus(std::string(kLivenessService), true);
    }
  }

  void sweep_storage_once() {
    auto r = sweep_storage(*store, *blobs, config.retention, clock.now_ms());
    if (!r.ok()) {
      spdlog::error("storage sweep failed: {}", std::string(r.status().message()));
    } else if (r->jobs_files_deleted + r->records_deleted + r->blobs.deleted > 0) {
      spdlog::info(
          "storage sweep: files of {} job(s) and {} record(s) past retention deleted, {} "
          "unreferenced blob(s) ({} bytes) collected, {} blob(s) kept",
          r->jobs_files_deleted, r->records_deleted, r->blobs.deleted, r->blobs.bytes_freed,
          r->blobs.examined - r->blobs.deleted);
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
  std::string store_origin;
  if (config.database.empty()) {
    auto sqlite = std::make_unique<SqliteJobStore>();
    SCANRIG_RETURN_IF_ERROR(sqlite->open((fs::path(config.data_dir) / "jobs.db").string()));
    m.store = std::move(sqlite);
  } else {
    auto pg = std::make_unique<PgJobStore>();
    SCANRIG_RETURN_IF_ERROR(pg->open(config.database));
    store_origin = pg->origin();
    m.store = std::move(pg);
  }
  if (config.blob_store == "postgres") {
    auto pg_blobs = std::make_unique<PgBlobStore>();
    SCANRIG_RETURN_IF_ERROR(pg_blobs->connect(config.database));
    m.blobs = std::move(pg_blobs);
  } else {
    auto files = std::make_unique<FileBlobStore>(
        config.blob_dir.empty() ? (fs::path(config.data_dir) / "blobs").string() : config.blob_dir);
    // A shared folder holds the other front ends' uploads in progress: only an hour-old
    // temporary file is a crash's leftover there (an upload idle for upload_idle_timeout_ms
    // is cut long before).
    SCANRIG_RETURN_IF_ERROR(files->init(config.blob_dir.empty() ? 0 : 3'600'000));
    m.blobs = std::move(files);
  }
  m.queue = std::make_unique<JobQueue>(*m.store, m.clock, config.queue);
  if (!config.database.empty()) {
    m.listener = std::make_unique<PgListener>();
    PgListenerSettings heard;
    heard.own_origin = store_origin;  // this queue wakes its own waiters for its own jobs
    SCANRIG_RETURN_IF_ERROR(m.listener->start(
        config.database, [q = m.queue.get()](int jobs) { q->changed_elsewhere(jobs); }, heard));
  }
  m.auth = std::make_unique<Authenticator>(config.tokens);
  const ServiceLimits& limits = config.limits;
  m.uploads = std::make_unique<StreamSlots>("uploads", limits.max_concurrent_uploads_per_tenant);
  m.watches = std::make_unique<StreamSlots>("watch streams", limits.max_watch_streams_per_tenant);
  m.downloads = std::make_unique<StreamSlots>("downloads", limits.max_download_streams_per_tenant);
  m.storage = std::make_unique<StorageBudget>(*m.blobs, *m.store, limits.max_stored_bytes,
                                              limits.max_stored_bytes_per_tenant);
  m.cutter = std::make_unique<IdleCutter>();
  m.watch_hub = std::make_unique<WatchHub>(*m.queue);
  m.upload_sessions = std::make_unique<UploadSessions>(*m.queue, *m.blobs, *m.storage, *m.uploads,
                                                       limits, config.template_names(), m.clock);
  m.rpc_metrics = std::make_unique<telemetry::RpcMetrics>(m.registry);
  m.metrics = std::make_unique<FrontEndMetrics>(m.registry, *m.store, *m.queue, m.clock);
  ServiceDeps deps{*m.queue,           *m.blobs,     *m.auth,    m.config,  *m.uploads,
                   *m.watches,         *m.downloads, *m.storage, *m.cutter, *m.watch_hub,
                   *m.upload_sessions, m.draining,   *m.metrics, *m.store,  m.clock};
  m.job_service = make_job_service(deps);
  m.worker_service = make_worker_service(deps);

  SCANRIG_ASSIGN_OR_RETURN(auto creds, credentials(config, /*for_workers=*/false));
  SCANRIG_ASSIGN_OR_RETURN(auto worker_creds, credentials(config, /*for_workers=*/true));
  grpc::EnableDefaultHealthCheckService(true);
  SCANRIG_ASSIGN_OR_RETURN(m.server, build_server(config.listen, creds, m.job_service.get(),
                                                  "scanrig-clients", *m.rpc_metrics, &m.address));
  SCANRIG_ASSIGN_OR_RETURN(m.worker_server,
                           build_server(config.worker_listen, worker_creds, m.worker_service.get(),
                                        "scanrig-workers", *m.rpc_metrics, &m.worker_address));
  if (!config.http_listen.empty()) {
    HttpServerSettings http;
    http.listen = config.http_listen;
    http.threads = config.http_threads;
    http.cors_allowed_origins = config.cors_allowed_origins;
    // Longest prefix first: the library takes the first folder whose prefix matches.
    if (!config.http_three_dir.empty()) {
      http.static_dirs.push_back({"/vendor/three/", config.http_three_dir});
    }
    if (!config.http_web_dir.empty()) http.static_dirs.push_back({"/", config.http_web_dir});
    http.tls_cert_file = config.tls_cert_file;
    http.tls_key_file = config.tls_key_file;
    // A PATCH of an upload is streamed but still bounded by this: scans go in several.
    http.max_body_bytes = 8 << 20;
    m.http = std::make_unique<HttpGateway>(deps, http);
    SCANRIG_RETURN_IF_ERROR(m.http->start());
    m.http_address = m.http->address();
  }
  if (!config.metrics_listen.empty()) {
    SCANRIG_ASSIGN_OR_RETURN(m.metrics_server,
                             telemetry::MetricsServer::start(config.metrics_listen, m.registry));
    m.metrics_address = m.metrics_server->address();
  }
  m.server->GetHealthCheckService()->SetServingStatus(true);
  m.worker_server->GetHealthCheckService()->SetServingStatus(true);
  m.set_live();
  m.sweeper =
      std::thread([&m] { m.every(m.config.queue.sweep_interval_ms, [&m] { m.sweep_leases(); }); });
  m.storage_sweeper = std::thread(
      [&m] { m.every(m.config.retention.sweep_interval_ms, [&m] { m.sweep_storage_once(); }); });
  m.health_checker = std::thread([&m] { m.every(1000, [&m] { m.check_health(); }); });
  // worker.addr, http.addr and metrics.addr first: whoever waits for server.addr finds them.
  write_address(fs::path(config.data_dir) / "worker.addr", m.worker_address);
  if (m.http) write_address(fs::path(config.data_dir) / "http.addr", m.http_address);
  if (m.metrics_server)
    write_address(fs::path(config.data_dir) / "metrics.addr", m.metrics_address);
  write_address(fs::path(config.data_dir) / "server.addr", m.address);
  spdlog::info("front end listening on {} for clients and {} for workers ({}), data in {}{}",
               m.address, m.worker_address, config.tls_cert_file.empty() ? "plaintext" : "TLS",
               config.data_dir,
               m.metrics_server ? ", metrics on http://" + m.metrics_address + "/metrics" : "");
  return std::unique_ptr<FrontEnd>(new FrontEnd(std::move(impl)));
}

const std::string& FrontEnd::address() const { return impl_->address; }

const std::string& FrontEnd::worker_address() const { return impl_->worker_address; }

const std::string& FrontEnd::http_address() const { return impl_->http_address; }

const std::string& FrontEnd::metrics_address() const { return impl_->metrics_address; }

void FrontEnd::drain() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mutex);
    if (m.stopped || m.draining.exchange(true)) return;
  }
  spdlog::info("draining: NOT_SERVING, finishing in-flight calls (grace {} ms)",
               m.config.drain_grace_ms);
  m.server->GetHealthCheckService()->SetServingStatus(false);
  m.worker_server->GetHealthCheckService()->SetServingStatus(false);
  // The HTTP gateway first: its event streams end at once, then its handlers return.
  if (m.http) m.http->stop();
  m.queue->shutdown();  // ends lease long-polls and watches at once
  const auto deadline =
      std::chrono::system_clock::now() + std::chrono::milliseconds(m.config.drain_grace_ms);
  m.server->Shutdown(deadline);
  m.worker_server->Shutdown(deadline);
  {
    std::lock_guard lock(m.mutex);
    m.stop_sweeper = true;
  }
  m.cv.notify_all();
  if (m.sweeper.joinable()) m.sweeper.join();
  if (m.storage_sweeper.joinable()) m.storage_sweeper.join();
  if (m.health_checker.joinable()) m.health_checker.join();
  if (m.listener) m.listener->stop();
  m.metrics_server.reset();  // scraped until the end of the drain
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
