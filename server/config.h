#pragma once
// The front end's configuration file (JSON) and bearer-token authentication.
//
//   {"listen": "127.0.0.1:7443",                          // clients (JobService)
//    "worker_listen": "127.0.0.1:0",                       // workers (WorkerService), own server
//    "data_dir": "/var/lib/scanrig",                       // jobs.db + blobs/
//    "database": "",               // "" = SQLite in data_dir; else a PostgreSQL connection
//                                  // string: several front ends then share one queue
//    "blob_dir": "",               // "" = data_dir/blobs; a folder front ends may share
//    "blob_store": "files",        // or "postgres": blobs in `database` (docs/blob_stores.md)
//    "tls": {"cert_file": "server.crt", "key_file": "server.key",   // optional; both or none
//            "client_ca_file": "",                         // optional: require client certs
//            "embedded_workers": {"ca_file": "ca.pem",     // what the workers --workers
//                                 "cert_file": "", "key_file": ""}},   // starts connect with
//    "tokens": [{"token": "s3cret", "tenant": "booth-7", "role": "client"},   // client |
//               {"token": "w0rker", "tenant": "ops", "role": "worker"}],     // operator | worker
//    "tokens_file": "secret/tokens.json",   // optional: more tokens, the same array in a file
//    "templates": [{"name": "mannequin", "description": "..."}],
//    "limits": {"max_scan_bytes": 536870912, "max_landmarks": 256, ...},     // ServiceLimits
//    "queue": {"lease_ttl_ms": 60000, "heartbeat_interval_ms": 10000, ...},  // QueueSettings
//    "retention": {"files_ms": 2592000000, "records_ms": 0,                // RetentionSettings
//                  "tenants": {"booth-7": {"files_ms": 604800000}}, "sweep_interval_ms": 60000},
//    "http": {"listen": "127.0.0.1:8080", "threads": 16,   // HTTP/JSON gateway; "" = off
//             "cors_allowed_origins": ["https://portal.example"],   // docs/http_api.md
//             "web_dir": "web", "three_dir": "build/tools/threejs/node_modules/three"},
//    "drain_grace_ms": 30000,
//    "metrics_listen": "0.0.0.0:9464"}                     // optional: Prometheus /metrics
//
//   StatusOr<ServerConfig> config = load_config("scanrig-server.json");
//   Authenticator auth(config->tokens);
//   StatusOr<Principal> who = auth.authenticate("Bearer s3cret");
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "server/job_queue.h"
#include "server/limits.h"
#include "server/retention.h"

namespace scanrig::service {

struct TokenEntry {
  std::string token;
  std::string tenant;
  Role role = Role::kClient;
};

struct TemplateEntry {
  std::string name;
  std::string description;
};

struct ServerConfig {
  std::string listen = "127.0.0.1:7443";
  /// The WorkerService's own gRPC server, with its own threads, so that no number of client
  /// calls can starve leases and heartbeats. Port 0 picks a free one (written to
  /// data_dir/worker.addr); the default keeps it on this machine.
  std::string worker_listen = "127.0.0.1:0";
  std::string data_dir;
  /// "" keeps the jobs in SQLite (data_dir/jobs.db, one front end); otherwise a libpq
  /// connection string of the PostgreSQL database that several front ends share
  /// (server/pg_job_store.h).
  std::string database;
  /// Where blobs are kept; "" = data_dir/blobs. Front ends sharing a queue share this folder
  /// (content-addressed, so any of them can serve any blob).
  std::string blob_dir;
  /// Where blobs are kept (docs/blob_stores.md): "files" in blob_dir, or "postgres" in the
  /// `database` (front ends on different machines, no shared folder).
  std::string blob_store = "files";
  std::string tls_cert_file;  ///< PEM; TLS is on when this and tls_key_file are set
  std::string tls_key_file;
  /// PEM; when set, workers must present a certificate it signed (mTLS on worker_listen).
  std::string tls_client_ca_file;
  /// For the workers `scanrig-server --workers N` starts, when TLS is on: the PEM root they
  /// trust (the CA that signed tls_cert_file, for the worker address as they dial it) and,
  /// when tls_client_ca_file is set, the client certificate and key they present.
  std::string tls_embedded_ca_file;
  std::string tls_embedded_cert_file;
  std::string tls_embedded_key_file;
  std::vector<TokenEntry> tokens;
  std::vector<TemplateEntry> templates = {
      {"mannequin", "generated humanoid control model (skeleton + ~1000-vertex skinned mesh)"},
      {"makehuman", "control model imported from the MakeHuman base mesh"}};
  ServiceLimits limits;
  QueueSettings queue;
  RetentionSettings retention;
  /// The HTTP/JSON gateway's address (docs/http_api.md); "" = no gateway. Port 0 picks a free
  /// one (written to data_dir/http.addr). TLS with the same certificate as gRPC when set.
  std::string http_listen;
  /// Its request threads; event streams and downloads are capped at half of them, so plain
  /// calls always find one.
  int http_threads = 16;
  /// Origins browsers may call the gateway from ("*" = any); empty = none (no CORS).
  std::vector<std::string> cors_allowed_origins;
  /// The web page's folder (the repository's web/), served under "/" by the gateway; "" =
  /// no page. Its three.js comes from `three_dir`, the npm package's folder, served under
  /// "/vendor/three/" (deploy/install-deps.sh installs it): nothing from a CDN.
  std::string http_web_dir;
  std::string http_three_dir;
  /// After SIGTERM: how long in-flight calls (uploads) may run before they are cancelled.
  int64_t drain_grace_ms = 30'000;
  /// host:port of the Prometheus /metrics endpoint, an HTTP server of its own ("" = none;
  /// port 0 picks a free one, written to data_dir/metrics.addr).
  std::string metrics_listen;

  Status validate() const;
  std::vector<std::string> template_names() const;
};

/// Reads and validates a config file; relative paths are relative to the file's folder. An
/// unknown key at any level is refused (InvalidArgument naming it and the known ones).
StatusOr<ServerConfig> load_config(const std::string& path);
/// Writes a config for a single-machine deployment with fresh random tokens for a client
/// (tenant "local"), an operator and a worker; the client and worker tokens are also written
/// to client.token and worker.token beside it (mode 0600).
Status write_local_config(const std::string& path, const std::string& data_dir,
                          const std::string& listen);

/// The TLS options (`--tls-ca`, `--tls-cert`, `--tls-key`) of the workers the front end starts
/// and supervises; none when TLS is off. FailedPrecondition naming the missing tls setting when
/// they could not connect (TLS without embedded_workers.ca_file, or a client CA without a
/// client certificate for them).
StatusOr<std::vector<std::string>> embedded_worker_tls_args(const ServerConfig& config);

StatusOr<Role> parse_role(std::string_view name);
std::string_view role_name(Role role);

/// Maps bearer tokens to principals. Tokens are kept only as SHA-256 digests.
class Authenticator {
 public:
  explicit Authenticator(const std::vector<TokenEntry>& tokens);
  /// `authorization` is the metadata value ("Bearer <token>"). Unauthenticated when it is
  /// missing, malformed or unknown; the message never echoes the token.
  StatusOr<Principal> authenticate(std::string_view authorization) const;

 private:
  std::map<std::string, Principal> by_digest_;
};

}  // namespace scanrig::service
