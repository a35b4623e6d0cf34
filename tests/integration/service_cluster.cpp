#include "integration/service_cluster.h"

// g++ 12 reports a false -Wrestrict on std::string concatenation at -O3 (GCC PR 105651).
#pragma GCC diagnostic ignored "-Wrestrict"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "proto/contract/ids.h"
#include "proto/rpc_util.h"
#include "server/blob_store.h"

namespace scanrig::testing {
namespace fs = std::filesystem;
namespace v1 = scanrig::v1;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

namespace {

// The front end and the worker the cluster runs: this build's, or those of the folder
// $SCANRIG_TEST_SERVICE_BUILD names (a sanitizer build's server/ and worker/, so that its
// front end and worker run these tests while the CLI and the runner stay this build's).
std::string service_exe(const char* built, const char* relative) {
  const char* other = std::getenv("SCANRIG_TEST_SERVICE_BUILD");
  return other && *other ? std::string(other) + "/" + relative : std::string(built);
}
std::string server_exe() { return service_exe(SCANRIG_SERVER_EXE, "server/scanrig-server"); }
std::string worker_exe() { return service_exe(SCANRIG_WORKER_EXE, "worker/scanrig-worker"); }

}  // namespace

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const int port = ntohs(addr.sin_port);
  close(fd);
  return port;
}

pid_t spawn(const std::vector<std::string>& argv, const std::vector<std::string>& env,
            const std::string& out_path, const std::string& err_path, int64_t file_size_limit) {
  std::vector<std::string> args = argv;
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    for (const auto& e : env) putenv(strdup(e.c_str()));
    const int out = open(out_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(out, 1);
    dup2(err, 2);
    const int null_fd = open("/dev/null", O_RDONLY);
    dup2(null_fd, 0);
    if (file_size_limit > 0) {
      const rlimit limit{static_cast<rlim_t>(file_size_limit),
                         static_cast<rlim_t>(file_size_limit)};
      setrlimit(RLIMIT_FSIZE, &limit);
    }
    execv(cargs[0], cargs.data());
    _exit(127);
  }
  return pid;
}

int wait_for(pid_t pid, int timeout_ms) {
  for (int waited = 0; waited <= timeout_ms; waited += 10) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  return -1;
}

void prepare_call(grpc::ClientContext& ctx, const std::string& token) {
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
}

const Subject& small_subject() {
  static const Subject subject = [] {
    const std::string dir =
        (fs::temp_directory_path() / ("scanrig-subject-" + service::random_hex(4))).string();
    const std::string log = dir + ".log";
    const pid_t pid =
        spawn({SCANRIG_CLI_EXE, "synth", "--triangles", "10000", "--seed", "3", "--out", dir}, {},
              log, log);
    const int code = wait_for(pid, 120'000);
    EXPECT_EQ(code, 0) << "scanrig synth failed: " << slurp(log);
    return Subject{dir + "/scan.drc", dir + "/landmarks.json"};
  }();
  return subject;
}

int run_shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

namespace {

// A CA, a server certificate for 127.0.0.1 and a worker's client certificate, all signed by
// the CA, with openssl's command line.
void make_certificates(const std::string& dir) {
  fs::create_directories(dir);
  std::ofstream(dir + "/san.ext") << "subjectAltName=IP:127.0.0.1,DNS:localhost\n";
  const std::string q = " >>" + dir + "/openssl.log 2>&1";
  const std::string cd = "cd '" + dir + "' && ";
  const std::vector<std::string> steps = {
      "openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 "
      "-subj /CN=scanrig-test-ca",
      "openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr "
      "-subj /CN=127.0.0.1",
      "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 "
      "-extfile san.ext -out server.pem",
      "openssl req -newkey rsa:2048 -nodes -keyout worker.key -out worker.csr "
      "-subj /CN=scanrig-worker",
      "openssl x509 -req -in worker.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 "
      "-out worker.pem"};
  for (const auto& step : steps) {
    ASSERT_EQ(run_shell(cd + step + q), 0) << step << ": " << slurp(dir + "/openssl.log");
  }
}

}  // namespace

Cluster::Cluster(ClusterOptions options) : options_(options) {
  dir_ = (fs::temp_directory_path() / ("scanrig-cluster-" + service::random_hex(6))).string();
  fs::create_directories(dir_ + "/data");
  std::string tls;
  if (options_.tls || options_.mtls) {
    make_certificates(tls_dir());
    tls = R"( "tls": {"cert_file": ")" + tls_dir() + R"(/server.pem", "key_file": ")" + tls_dir() +
          R"(/server.key")" +
          (options_.mtls ? R"(, "client_ca_file": ")" + tls_dir() + R"(/ca.pem")" : "") +
          R"(, "embedded_workers": {"ca_file": ")" + tls_dir() + R"(/ca.pem")" +
          (options_.mtls ? R"(, "cert_file": ")" + tls_dir() + R"(/worker.pem", "key_file": ")" +
                               tls_dir() + R"(/worker.key")"
                         : "") +
          "}},\n";
  }
  address_ = "127.0.0.1:" + std::to_string(free_port());
  worker_address_ = "127.0.0.1:" + std::to_string(free_port());
  std::ofstream(dir_ + "/config.json")
      << R"({"listen": ")" << address_ << R"(", "worker_listen": ")" << worker_address_
      << R"(", "data_dir": ")" << dir_ << R"(/data",
)" << tls
      << (options_.database.empty() ? "" : R"( "database": ")" + options_.database + "\",\n")
      << (options_.blob_dir.empty() ? "" : R"( "blob_dir": ")" + options_.blob_dir + "\",\n")
      << (options_.blob_store.empty() ? "" : R"( "blob_store": ")" + options_.blob_store + "\",\n")
      << (options_.http
              ? R"( "http": {"listen": "127.0.0.1:0", "threads": 8, "web_dir": ")" +
                    options_.http_web_dir + R"(", "three_dir": ")" + options_.http_three_dir + R"(",
          "cors_allowed_origins": ["https://portal.example"]},
)"
              : "")
      << (options_.metrics_listen.empty()
              ? ""
              : R"( "metrics_listen": ")" + options_.metrics_listen + "\",\n")
      << R"( "drain_grace_ms": 5000,
 "tokens": [
  {"token": "client-token-tenant-a", "tenant": "tenant-a", "role": "client"},
  {"token": "client-token-tenant-b", "tenant": "tenant-b", "role": "client"},
  {"token": "operator-token-0001", "tenant": "ops", "role": "operator"},
  {"token": "worker-token-00001", "tenant": "workers", "role": "worker"}],
 "limits": {"max_scan_bytes": )"
      << options_.max_scan_bytes << R"(, "max_concurrent_uploads_per_tenant": 4,
            "max_watch_streams_per_tenant": )"
      << options_.max_watch_streams_per_tenant << R"(, "upload_idle_timeout_ms": )"
      << options_.upload_idle_timeout_ms << R"(, "max_stored_bytes": )" << options_.max_stored_bytes
      << R"(, "max_stored_bytes_per_tenant": )" << options_.max_stored_bytes_per_tenant << R"(},)"
      << (options_.retention_json.empty() ? ""
                                          : "\n \"retention\": " + options_.retention_json + ",")
      << R"(
 "queue": {"lease_ttl_ms": )"
      << options_.lease_ttl_ms << R"(, "heartbeat_interval_ms": )" << options_.heartbeat_interval_ms
      << R"(, "sweep_interval_ms": )" << options_.sweep_interval_ms << R"(, "max_attempts": )"
      << options_.max_attempts
      << R"(, "retry_base_ms": 100, "retry_cap_ms": 1000, "max_lease_wait_ms": 5000}}
)";
}

Cluster::~Cluster() {
  for (size_t i = 0; i < workers_.size(); ++i) {
    if (workers_[i] > 0) {
      kill(workers_[i], SIGCONT);
      kill(workers_[i], SIGKILL);
      wait_for(workers_[i], 5000);
    }
  }
  if (server_ > 0) {
    kill(server_, SIGKILL);
    wait_for(server_, 5000);
  }
  if (::testing::Test::HasFailure()) print_log_tails();
  if (!std::getenv("SCANRIG_KEEP_TEST_DIRS")) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

// A failed test's processes are gone with its folder: their last lines go to the test's output
// (CI keeps nothing else), the folder itself with SCANRIG_KEEP_TEST_DIRS=1.
void Cluster::print_log_tails() const {
  constexpr size_t kLines = 40;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir_, ec)) {
    if (entry.path().extension() != ".log") continue;
    std::istringstream text(slurp(entry.path().string()));
    std::vector<std::string> lines;
    for (std::string line; std::getline(text, line);) lines.push_back(line);
    const size_t from = lines.size() > kLines ? lines.size() - kLines : 0;
    std::string tail;
    for (size_t i = from; i < lines.size(); ++i) tail += "  " + lines[i].substr(0, 300) + "\n";
    std::printf("---- last %zu of %zu lines of %s ----\n%s", lines.size() - from, lines.size(),
                entry.path().filename().c_str(), tail.c_str());
  }
  std::fflush(stdout);
}

void Cluster::start_server() {
  ASSERT_LE(server_, 0) << "server already running";
  std::error_code ec;
  fs::remove(dir_ + "/data/server.addr", ec);
  fs::remove(dir_ + "/data/http.addr", ec);
  std::vector<std::string> argv = {server_exe(), "--config", dir_ + "/config.json", "--log-level",
                                   "info"};
  if (options_.embedded_workers > 0) {
    argv.insert(argv.end(), {"--workers", std::to_string(options_.embedded_workers), "--worker-exe",
                             worker_exe(), "--runner-exe", SCANRIG_RUNNER_EXE});
  }
  server_ =
      spawn(argv, {}, dir_ + "/server.out", dir_ + "/server.log", options_.server_file_size_limit);
  for (int i = 0; i < 1000 && !fs::exists(dir_ + "/data/server.addr"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(fs::exists(dir_ + "/data/server.addr"))
      << "scanrig-server did not start: " << slurp(dir_ + "/server.log");
  if (options_.http) {
    http_address_ = slurp(dir_ + "/data/http.addr");  // written before server.addr
    while (!http_address_.empty() &&
           std::isspace(static_cast<unsigned char>(http_address_.back()))) {
      http_address_.pop_back();
    }
    ASSERT_FALSE(http_address_.empty()) << "no http.addr: " << slurp(dir_ + "/server.log");
  }
}

int Cluster::stop_server(int sig) {
  if (server_ <= 0) return -1;
  kill(server_, sig);
  const int code = wait_for(server_, 20'000);
  server_ = -1;
  return code;
}

pid_t Cluster::start_worker(int index, const std::vector<std::string>& extra,
                            const std::string& work_dir) {
  if (static_cast<int>(workers_.size()) <= index)
    workers_.resize(static_cast<size_t>(index) + 1, -1);
  // `extra` may name the front ends itself (a target naming several).
  const bool own_server = std::find(extra.begin(), extra.end(), "--server") != extra.end();
  std::vector<std::string> argv = {
      worker_exe(),
      "--server",
      own_server ? *(std::find(extra.begin(), extra.end(), "--server") + 1) : worker_address_,
      "--runner",
      SCANRIG_RUNNER_EXE,
      "--work-dir",
      work_dir.empty() ? dir_ + "/work" + std::to_string(index) : work_dir,
      "--worker-id",
      "w" + std::to_string(index),
      "--lease-wait-ms",
      "2000",
      "--max-memory-mb",
      "8192"};
  if (options_.tls || options_.mtls) argv.insert(argv.end(), {"--tls-ca", tls_dir() + "/ca.pem"});
  if (options_.mtls) {
    argv.insert(argv.end(),
                {"--tls-cert", tls_dir() + "/worker.pem", "--tls-key", tls_dir() + "/worker.key"});
  }
  if (!options_.pipeline_until.empty()) {
    argv.push_back("--pipeline-until");
    argv.push_back(options_.pipeline_until);
  }
  for (size_t i = 0; i < extra.size(); ++i) {
    if (extra[i] == "--server") {
      ++i;  // given above
    } else {
      argv.push_back(extra[i]);
    }
  }
  const std::string log = dir_ + "/worker" + std::to_string(index) + ".log";
  workers_[static_cast<size_t>(index)] = spawn(argv, {"SCANRIG_TOKEN=" + worker_token()}, log, log);
  return workers_[static_cast<size_t>(index)];
}

namespace {

struct ProcStat {
  char state = 0;  ///< 'R', 'S', ...; 'Z' and 'X' are dead
  pid_t ppid = 0;
  bool alive() const { return state != 'Z' && state != 'X'; }
};

// /proc/PID/stat: "pid (comm) state ppid ..."; comm may hold spaces, so parse after ')'.
std::optional<ProcStat> read_proc_stat(const std::string& pid) {
  const std::string stat = slurp("/proc/" + pid + "/stat");
  const size_t close = stat.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::istringstream rest(stat.substr(close + 1));
  ProcStat out;
  if (!(rest >> out.state >> out.ppid)) return std::nullopt;
  return out;
}

}  // namespace

std::vector<pid_t> Cluster::children_of(pid_t parent) {
  std::vector<pid_t> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    const auto stat = read_proc_stat(name);
    if (stat && stat->ppid == parent && stat->alive()) out.push_back(std::stoi(name));
  }
  return out;
}

bool Cluster::process_alive(pid_t pid) {
  const auto stat = read_proc_stat(std::to_string(pid));
  return stat && stat->alive();
}

void Cluster::signal_worker(int index, int sig) { kill(worker_pid(index), sig); }

void Cluster::kill_worker(int index) {
  const pid_t pid = worker_pid(index);
  if (pid <= 0) return;
  kill(pid, SIGKILL);
  wait_for(pid, 5000);
  workers_[static_cast<size_t>(index)] = -1;
}

pid_t Cluster::worker_pid(int index) const {
  return index < static_cast<int>(workers_.size()) ? workers_[static_cast<size_t>(index)] : -1;
}

bool Cluster::worker_alive(int index) {
  const pid_t pid = worker_pid(index);
  if (pid <= 0) return false;
  int status = 0;
  return waitpid(pid, &status, WNOHANG) == 0;
}

CliResult Cluster::cli(const std::vector<std::string>& args, const std::string& token) {
  std::vector<std::string> argv = {SCANRIG_CLI_EXE};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string id = service::random_hex(4);
  const std::string out = dir_ + "/cli-" + id + ".out", err = dir_ + "/cli-" + id + ".err";
  const pid_t pid = spawn(
      argv,
      {"SCANRIG_SERVER=" + address_, "SCANRIG_TOKEN=" + (token.empty() ? client_token() : token)},
      out, err);
  CliResult r;
  r.exit_code = wait_for(pid, 240'000);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::unique_ptr<v1::JobService::Stub> Cluster::job_stub() const {
  const bool tls = options_.tls || options_.mtls;
  return v1::JobService::NewStub(rpc::make_channel(address_, tls ? tls_dir() + "/ca.pem" : ""));
}

std::unique_ptr<v1::WorkerService::Stub> Cluster::worker_stub() const {
  const bool tls = options_.tls || options_.mtls;
  return v1::WorkerService::NewStub(
      rpc::make_channel(worker_address_, tls ? tls_dir() + "/ca.pem" : "",
                        options_.mtls ? tls_dir() + "/worker.pem" : "",
                        options_.mtls ? tls_dir() + "/worker.key" : ""));
}

v1::Job Cluster::get_job(const std::string& id) const {
  auto stub = job_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, operator_token());
  v1::GetJobRequest req;
  req.set_job_id(id);
  v1::Job job;
  if (!stub->GetJob(&ctx, req, &job).ok()) return v1::Job();
  return job;
}

std::vector<v1::Job> Cluster::wait_terminal(const std::vector<std::string>& ids,
                                            int timeout_s) const {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  std::vector<v1::Job> jobs(ids.size());
  while (true) {
    bool all = true;
    for (size_t i = 0; i < ids.size(); ++i) {
      jobs[i] = get_job(ids[i]);
      const auto s = jobs[i].state();
      if (s != v1::JOB_STATE_SUCCEEDED && s != v1::JOB_STATE_FAILED &&
          s != v1::JOB_STATE_CANCELLED) {
        all = false;
      }
    }
    if (all || std::chrono::steady_clock::now() > deadline) return jobs;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

std::unique_ptr<service::SqliteJobStore> Cluster::open_store() const {
  auto store = std::make_unique<service::SqliteJobStore>();
  const Status s = store->open(dir_ + "/data/jobs.db", /*read_only=*/true);
  EXPECT_TRUE(s.ok()) << s;
  return store;
}

int64_t Cluster::blob_count() const {
  return service::FileBlobStore(dir_ + "/data/blobs").count_blobs();
}

int64_t Cluster::temp_blob_count() const {
  return service::FileBlobStore(dir_ + "/data/blobs").count_temporary();
}

}  // namespace scanrig::testing
