#pragma once
// Real processes on 127.0.0.1 for the service's integration tests: a front end
// (scanrig-server), workers (scanrig-worker running the real `scanrig run`), and the CLI.
//
//   Cluster c({.max_attempts = 10});
//   c.start_server();
//   c.start_worker(0); c.start_worker(1);
//   CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
//   c.kill_worker(0, SIGKILL);
//   c.stop_server();                          // SIGTERM, waits
//   auto store = c.open_store();              // read-only, for invariant checks
#include <signal.h>
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "scanrig/v1/job_service.grpc.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "server/sqlite_job_store.h"

namespace scanrig::testing {

struct ClusterOptions {
  int max_attempts = 3;
  int64_t lease_ttl_ms = 3000;
  int64_t heartbeat_interval_ms = 400;
  int64_t sweep_interval_ms = 300;
  int64_t max_scan_bytes = 8 << 20;
  int max_watch_streams_per_tenant = 32;
  int64_t upload_idle_timeout_ms = 30'000;
  /// limits.max_stored_bytes and limits.max_stored_bytes_per_tenant (0: no cap).
  int64_t max_stored_bytes = 0;
  int64_t max_stored_bytes_per_tenant = 0;
  /// The config's "retention" object as JSON text ("" = the defaults).
  std::string retention_json;
  /// The config's `database` (a PostgreSQL connection string; "" = SQLite in the cluster's
  /// folder) and `blob_dir` ("" = the front end's own): set both for front ends that share
  /// one queue.
  std::string database;
  std::string blob_dir;
  /// The config's `blob_store` ("" = the default, "files"; "postgres": blobs in `database`).
  std::string blob_store;
  /// RLIMIT_FSIZE of the front end, bytes (0: unlimited): a disk that fills up.
  int64_t server_file_size_limit = 0;
  /// Workers run `scanrig run --until` this stage ("" = the whole pipeline).
  std::string pipeline_until;
  /// start_server() runs the front end with `--workers N`: workers it starts and supervises.
  int embedded_workers = 0;
  /// TLS on both ports with a CA and certificates made by `openssl` in the cluster's folder
  /// (tls_dir()/ca.pem, server.pem, worker.pem); `mtls` also asks workers for a certificate.
  /// The embedded workers are given the CA (and with `mtls` worker.pem) by the config.
  bool tls = false;
  bool mtls = false;
  /// The HTTP/JSON gateway on a free port (http_address()), 8 threads, CORS for
  /// https://portal.example only.
  bool http = false;
  /// With `http`: the config's http.web_dir and http.three_dir (the web page and three.js's
  /// npm folder; "" = none).
  std::string http_web_dir;
  std::string http_three_dir;
  /// The config's metrics_listen ("" = no /metrics endpoint); the bound address is then in
  /// dir()/data/metrics.addr.
  std::string metrics_listen;
};

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// A synthetic subject made once per test binary with `scanrig synth` (small).
struct Subject {
  std::string scan;       ///< scan.drc
  std::string landmarks;  ///< landmarks.json
};
const Subject& small_subject();

class Cluster {
 public:
  explicit Cluster(ClusterOptions options = {});
  ~Cluster();  // kills whatever is still running, removes the folder

  void start_server();
  /// SIGTERM (drain) or SIGKILL; waits for the exit.
  int stop_server(int sig = SIGTERM);
  /// A worker in dir()/work<index>, or in `work_dir` when given, on this front end's worker
  /// port unless `extra` has its own --server.
  pid_t start_worker(int index, const std::vector<std::string>& extra = {},
                     const std::string& work_dir = "");
  void signal_worker(int index, int sig);
  /// SIGKILL and reap.
  void kill_worker(int index);
  pid_t worker_pid(int index) const;
  bool worker_alive(int index);

  /// Runs the CLI with --server and the tenant-A client token in the environment.
  CliResult cli(const std::vector<std::string>& args, const std::string& token = "");

  const std::string& address() const { return address_; }
  /// The WorkerService's own port.
  const std::string& worker_address() const { return worker_address_; }
  /// The HTTP gateway's "127.0.0.1:<port>" (options.http), read once the server started.
  const std::string& http_address() const { return http_address_; }
  pid_t server_pid() const { return server_; }
  const std::string& dir() const { return dir_; }
  std::string tls_dir() const { return dir_ + "/tls"; }
  std::string client_token() const { return "client-token-tenant-a"; }
  std::string other_tenant_token() const { return "client-token-tenant-b"; }
  std::string operator_token() const { return "operator-token-0001"; }
  std::string worker_token() const { return "worker-token-00001"; }

  std::unique_ptr<scanrig::v1::JobService::Stub> job_stub() const;
  std::unique_ptr<scanrig::v1::WorkerService::Stub> worker_stub() const;
  /// GetJob with the operator token; the job or a default Job on error.
  scanrig::v1::Job get_job(const std::string& id) const;
  /// Polls until every job is terminal or `timeout_s` passes; returns the last states.
  std::vector<scanrig::v1::Job> wait_terminal(const std::vector<std::string>& ids,
                                              int timeout_s) const;
  /// The job store, opened read-only (stop the server first for a settled view).
  std::unique_ptr<service::SqliteJobStore> open_store() const;
  /// Live processes (not zombies) whose parent is `parent`.
  static std::vector<pid_t> children_of(pid_t parent);
  /// Whether `pid` is a live process (neither gone nor a zombie).
  static bool process_alive(pid_t pid);
  int64_t blob_count() const;
  int64_t temp_blob_count() const;

 private:
  /// The last lines of every process's log in the folder, printed (a failed test's only trace).
  void print_log_tails() const;
  ClusterOptions options_;
  std::string dir_;
  std::string address_;
  std::string worker_address_;
  std::string http_address_;
  pid_t server_ = -1;
  std::vector<pid_t> workers_;
};

/// Runs a shell command line; its exit code.
int run_shell(const std::string& command);

/// A free TCP port on 127.0.0.1 (free when asked: bind it soon).
int free_port();
/// Starts argv[0] (a path) with `env` ("NAME=value") added, stdin from /dev/null, stdout and
/// stderr appended to the two files (RLIMIT_FSIZE when file_size_limit > 0).
pid_t spawn(const std::vector<std::string>& argv, const std::vector<std::string>& env,
            const std::string& out_path, const std::string& err_path, int64_t file_size_limit = 0);
/// Waits up to timeout_ms for `pid` to exit: its exit code (128 + signal if killed), or -1
/// after killing it with SIGKILL when it did not exit in time.
int wait_for(pid_t pid, int timeout_ms);

/// A whole file's bytes ("" if it cannot be read).
std::string slurp(const std::string& path);

/// Sets `authorization` on a context with a 10 s deadline.
void prepare_call(grpc::ClientContext& ctx, const std::string& token);

}  // namespace scanrig::testing
