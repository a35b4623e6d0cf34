// scanrig-server: the front end. With --workers N it is the embedded one-machine default:
// SQLite + a blob folder under --data, plus N scanrig-worker processes it supervises.
//
//   scanrig-server --data /tmp/scanrig --workers 2        # writes /tmp/scanrig/config.json
//   export SCANRIG_TOKEN=$(cat /tmp/scanrig/client.token)  # with fresh tokens the first time
//   scanrig submit scan.drc --landmarks scan.landmarks.json --server $(cat
//   /tmp/scanrig/server.addr) --wait
//
// SIGTERM or SIGINT drains: workers are told to stop (they give their jobs back), health goes
// NOT_SERVING, new calls are refused, in-flight calls get drain_grace_ms, then it exits 0.
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "core/log.h"
#include "server/config.h"
#include "server/front_end.h"

namespace fs = std::filesystem;
using namespace scanrig::service;

namespace {

std::string self_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

// Starts and restarts the embedded workers.
class WorkerSupervisor {
 public:
  WorkerSupervisor(std::vector<std::string> argv_base, std::string token, std::string work_root,
                   int count)
      : argv_base_(std::move(argv_base)),
        token_(std::move(token)),
        work_root_(std::move(work_root)),
        count_(count) {}

  void start(const sigset_t& original_mask) {
    mask_ = original_mask;
    for (int i = 0; i < count_; ++i) spawn(i);
    thread_ = std::thread([this] { reap_loop(); });
  }

  void stop() {
    stopping_ = true;
    std::vector<pid_t> pids;
    {
      std::lock_guard lock(mutex_);
      for (const auto& [pid, index] : running_) pids.push_back(pid);
    }
    for (pid_t pid : pids) kill(pid, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard lock(mutex_);
        if (running_.empty()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    {
      std::lock_guard lock(mutex_);
      for (const auto& [pid, index] : running_) kill(pid, SIGKILL);
    }
    done_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  void spawn(int index) {
    const std::string work_dir = work_root_ + "/w" + std::to_string(index);
    std::vector<std::string> args = argv_base_;
    args.push_back("--work-dir");
    args.push_back(work_dir);
    args.push_back("--worker-id");
    args.push_back("embedded-" + std::to_string(index));
    const pid_t supervisor = getpid();
    const pid_t pid = fork();
    if (pid == 0) {
      // A supervised worker dies with its supervisor: a front end killed with SIGKILL must not
      // leave workers that reconnect to its successor beside the successor's own. SIGTERM, so
      // the worker gives its job back; the check closes the race with a parent already gone.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != supervisor) _exit(0);
      sigprocmask(SIG_SETMASK, &mask_, nullptr);
      setenv("SCANRIG_TOKEN", token_.c_str(), 1);
      std::vector<char*> cargs;
      for (auto& a : args) cargs.push_back(a.data());
      cargs.push_back(nullptr);
      execv(cargs[0], cargs.data());
      std::fprintf(stderr, "scanrig-server: cannot start %s: %s\n", cargs[0], std::strerror(errno));
      _exit(127);
    }
    if (pid < 0) {
      spdlog::error("cannot fork worker {}: {}", index, std::strerror(errno));
      return;
    }
    std::lock_guard lock(mutex_);
    running_[pid] = index;
    spdlog::info("started worker {} (pid {})", index, pid);
  }

  void reap_loop() {
    while (!done_) {
      int status = 0;
      const pid_t pid = waitpid(-1, &status, WNOHANG);
      if (pid <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      int index = -1;
      {
        std::lock_guard lock(mutex_);
        auto it = running_.find(pid);
        if (it == running_.end()) continue;
        index = it->second;
        running_.erase(it);
      }
      if (stopping_) continue;
      spdlog::warn("worker {} (pid {}) exited ({}); restarting in 1 s", index, pid,
                   WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status))
                                       : "status " + std::to_string(WEXITSTATUS(status)));
      std::this_thread::sleep_for(std::chrono::seconds(1));
      if (!stopping_) spawn(index);
    }
  }

  std::vector<std::string> argv_base_;
  std::string token_;
  std::string work_root_;
  int count_;
  sigset_t mask_{};
  std::mutex mutex_;
  std::map<pid_t, int> running_;
  std::atomic<bool> stopping_{false}, done_{false};
  std::thread thread_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "scanrig-server: the scanrig front end (gRPC job and worker services, HTTP/JSON gateway)"};
  std::string config_path, data_dir = "scanrig-data", listen, worker_listen, http_listen;
  std::string metrics_listen, web_dir, three_dir;
  std::string log_level = "info";
  std::string worker_exe = self_dir() + "/../worker/scanrig-worker";
  std::string runner_exe = self_dir() + "/../worker/scanrig-runner";
  int workers = 0;
  bool check_config = false;
  app.add_option("--config", config_path,
                 "config file (JSON); default: DATA/config.json, created with fresh tokens");
  app.add_option("--data", data_dir, "data folder for the generated config")->capture_default_str();
  app.add_option("--listen", listen,
                 "host:port to listen on (overrides the config; port 0 "
                 "picks a free one, written to DATA/server.addr)");
  app.add_option("--worker-listen", worker_listen,
                 "host:port of the worker service (overrides the config; default 127.0.0.1:0, "
                 "written to DATA/worker.addr)");
  app.add_option("--http-listen", http_listen,
                 "host:port of the HTTP/JSON gateway (docs/http_api.md; overrides the config's "
                 "http.listen; port 0 picks a free one, written to DATA/http.addr)");
  app.add_option("--web-dir", web_dir,
                 "the web page's folder (the repository's web/), served by the HTTP gateway "
                 "under / (overrides the config's http.web_dir)");
  app.add_option("--three-dir", three_dir,
                 "three.js's npm package folder, served under /vendor/three/ for the web page "
                 "(overrides http.three_dir; deploy/install-deps.sh installs it in "
                 "build/tools/threejs/node_modules/three)");
  app.add_option("--metrics-listen", metrics_listen,
                 "host:port of the Prometheus /metrics endpoint (overrides the config's "
                 "metrics_listen; port 0 picks a free one, written to DATA/metrics.addr)");
  app.add_option("--workers", workers, "start and supervise this many scanrig-worker processes")
      ->check(CLI::Range(0, 64));
  app.add_option("--worker-exe", worker_exe, "the scanrig-worker executable")
      ->capture_default_str();
  app.add_option("--runner-exe", runner_exe, "the job runner the workers run attempts in")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  app.add_flag("--check-config", check_config,
               "read and validate the config (with the command line's overrides), print a "
               "summary and exit: 0 valid, 1 not; nothing is opened or bound");
  CLI11_PARSE(app, argc, argv);
  if (!scanrig::set_log_level_or_complain(log_level, "scanrig-server")) return 2;

  std::error_code ec;
  if (config_path.empty()) {
    fs::create_directories(data_dir, ec);
    const std::string abs_data = fs::absolute(data_dir).string();
    config_path = abs_data + "/config.json";
    if (!fs::exists(config_path)) {
      if (auto s =
              write_local_config(config_path, abs_data, listen.empty() ? "127.0.0.1:7443" : listen);
          !s.ok()) {
        std::fprintf(stderr, "scanrig-server: %s\n", std::string(s.message()).c_str());
        return 1;
      }
      spdlog::info("wrote {} with fresh tokens (client token in {}/client.token)", config_path,
                   abs_data);
    }
  }
  auto config = load_config(config_path);
  if (!config.ok()) {
    std::fprintf(stderr, "scanrig-server: %s\n", std::string(config.status().message()).c_str());
    return 1;
  }
  if (!listen.empty()) config->listen = listen;
  if (!worker_listen.empty()) config->worker_listen = worker_listen;
  if (!http_listen.empty()) config->http_listen = http_listen;
  if (!web_dir.empty()) config->http_web_dir = fs::absolute(web_dir).string();
  if (!three_dir.empty()) config->http_three_dir = fs::absolute(three_dir).string();
  if (!metrics_listen.empty()) config->metrics_listen = metrics_listen;
  if (check_config) {
    if (auto s = config->validate(); !s.ok()) {
      std::fprintf(stderr, "scanrig-server: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("%s: valid; listen %s, workers %s, metrics %s, %zu token(s), jobs in %s\n",
                config_path.c_str(), config->listen.c_str(), config->worker_listen.c_str(),
                config->metrics_listen.empty() ? "off" : config->metrics_listen.c_str(),
                config->tokens.size(), config->database.empty() ? "SQLite" : "PostgreSQL");
    return 0;
  }

  // A blob write past the file size limit (RLIMIT_FSIZE) must fail that upload with EFBIG,
  // not kill the front end with SIGXFSZ.
  signal(SIGXFSZ, SIG_IGN);
  // Signals are taken synchronously by sigwait below; every thread inherits the block.
  sigset_t stop_signals, original;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, &original);

  auto front_end = FrontEnd::start(*config);
  if (!front_end.ok()) {
    std::fprintf(stderr, "scanrig-server: %s\n", std::string(front_end.status().message()).c_str());
    return 1;
  }
  std::unique_ptr<WorkerSupervisor> supervisor;
  if (workers > 0) {
    std::string token;
    for (const auto& t : config->tokens) {
      if (t.role == Role::kWorker) {
        token = t.token;
        break;
      }
    }
    if (token.empty()) {
      std::fprintf(stderr, "scanrig-server: --workers needs a worker token in the config\n");
      (*front_end)->drain();
      return 1;
    }
    auto tls_args = embedded_worker_tls_args(*config);
    if (!tls_args.ok()) {
      std::fprintf(stderr, "scanrig-server: --workers: %s\n",
                   std::string(tls_args.status().message()).c_str());
      (*front_end)->drain();
      return 1;
    }
    std::vector<std::string> argv_base = {worker_exe, "--server", (*front_end)->worker_address(),
                                          "--runner", runner_exe, "--log-level",
                                          log_level};
    argv_base.insert(argv_base.end(), tls_args->begin(), tls_args->end());
    supervisor = std::make_unique<WorkerSupervisor>(std::move(argv_base), token,
                                                    config->data_dir + "/work", workers);
    supervisor->start(original);
  }
  std::printf(
      "scanrig-server listening on %s (workers: %s%s%s)\n", (*front_end)->address().c_str(),
      (*front_end)->worker_address().c_str(),
      (*front_end)->http_address().empty() ? "" : ", HTTP: ", (*front_end)->http_address().c_str());
  std::fflush(stdout);

  int sig = 0;
  sigwait(&stop_signals, &sig);
  spdlog::info("received {}, shutting down", sig == SIGTERM ? "SIGTERM" : "SIGINT");
  if (supervisor) supervisor->stop();
  (*front_end)->drain();
  return 0;
}
