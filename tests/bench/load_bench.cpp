// The embedded service under load: 64 concurrent clients, each submitting a small job and
// polling GetJob until it ends, then the next, for 60 s, against `scanrig-server --workers 2`
// (SQLite, the blob folder, two supervised workers running the whole pipeline). Prints the
// calls by status code (past the per-tenant upload cap a submit is RESOURCE_EXHAUSTED, which
// the client retries; nothing else is expected), SubmitJob and GetJob latency percentiles,
// jobs finished, and the front end's RSS idle, once warmed up by the load, and at the end.
// Not a test.
//
//   build/tests/bench/load_bench [--clients 64] [--seconds 60] [--triangles 10000]
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "proto/contract/ids.h"
#include "proto/contract/sha256.h"
#include "scanrig/v1/job_service.grpc.pb.h"

namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using Steady = std::chrono::steady_clock;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

pid_t spawn(const std::vector<std::string>& argv, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const std::string l = log.string();
    if (!freopen(l.c_str(), "a", stdout) || !freopen(l.c_str(), "a", stderr)) _exit(126);
    execv(args[0], args.data());
    _exit(127);
  }
  return pid;
}

long rss_kib(pid_t pid) {
  std::istringstream status(slurp("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

struct Tally {
  std::mutex mutex;
  std::map<std::string, long> submit_codes, get_codes;
  std::vector<double> submit_ms, get_ms;
  long jobs_done = 0, jobs_succeeded = 0;
};

double ms_since(Steady::time_point t) {
  return std::chrono::duration<double, std::milli>(Steady::now() - t).count();
}

std::string code_name(grpc::StatusCode c) {
  static const std::map<int, std::string> names = {{0, "OK"},
                                                   {1, "CANCELLED"},
                                                   {3, "INVALID_ARGUMENT"},
                                                   {4, "DEADLINE_EXCEEDED"},
                                                   {5, "NOT_FOUND"},
                                                   {8, "RESOURCE_EXHAUSTED"},
                                                   {9, "FAILED_PRECONDITION"},
                                                   {13, "INTERNAL"},
                                                   {14, "UNAVAILABLE"}};
  auto it = names.find(static_cast<int>(c));
  return it == names.end() ? "code " + std::to_string(static_cast<int>(c)) : it->second;
}

void client_loop(const std::string& address, const std::string& token, const std::string& scan,
                 const std::string& landmarks, Steady::time_point end, Tally& tally, int index) {
  grpc::ChannelArguments args;
  args.SetInt("scanrig.channel", index);  // a connection per client, as separate booths have
  auto stub = v1::JobService::NewStub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
  const std::string digest = scanrig::service::sha256_of(scan).value();
  while (Steady::now() < end) {
    v1::SubmitJobResponse submitted;
    grpc::Status st;
    const auto t0 = Steady::now();
    {
      grpc::ClientContext ctx;
      ctx.AddMetadata("authorization", "Bearer " + token);
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
      auto writer = stub->SubmitJob(&ctx, &submitted);
      v1::SubmitJobRequest msg;
      auto* h = msg.mutable_header();
      h->set_landmarks_json(landmarks);
      h->set_scan_size(static_cast<int64_t>(scan.size()));
      h->set_scan_sha256(digest);
      writer->Write(msg);
      msg.Clear();
      msg.set_chunk(scan);
      writer->Write(msg);
      writer->WritesDone();
      st = writer->Finish();
    }
    {
      std::lock_guard lock(tally.mutex);
      tally.submit_codes[code_name(st.error_code())]++;
      tally.submit_ms.push_back(ms_since(t0));
    }
    if (!st.ok()) {  // the tenant's upload cap: back off a little, as the CLI's retry does
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    while (Steady::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      grpc::ClientContext ctx;
      ctx.AddMetadata("authorization", "Bearer " + token);
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      v1::GetJobRequest req;
      req.set_job_id(submitted.job().job_id());
      v1::Job job;
      const auto g0 = Steady::now();
      const grpc::Status gs = stub->GetJob(&ctx, req, &job);
      std::lock_guard lock(tally.mutex);
      tally.get_codes[code_name(gs.error_code())]++;
      tally.get_ms.push_back(ms_since(g0));
      const auto s = job.state();
      if (gs.ok() && (s == v1::JOB_STATE_SUCCEEDED || s == v1::JOB_STATE_FAILED ||
                      s == v1::JOB_STATE_CANCELLED)) {
        ++tally.jobs_done;
        tally.jobs_succeeded += s == v1::JOB_STATE_SUCCEEDED ? 1 : 0;
        break;
      }
    }
  }
}

void print_codes(const char* call, const std::map<std::string, long>& codes) {
  for (const auto& [code, n] : codes)
    std::printf("| %-9s | %-20s | %8ld |\n", call, code.c_str(), n);
}

}  // namespace

int main(int argc, char** argv) {
  int clients = 64, seconds = 60, triangles = 10000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--clients") == 0) clients = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--seconds") == 0) seconds = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--triangles") == 0) triangles = std::atoi(argv[i + 1]);
  }
  const fs::path dir =
      fs::temp_directory_path() / ("scanrig-load-" + scanrig::service::random_hex(4));
  fs::create_directories(dir);
  const pid_t synth = spawn({SCANRIG_CLI_EXE, "synth", "--triangles", std::to_string(triangles),
                             "--seed", "3", "--out", (dir / "subject").string()},
                            dir / "synth.log");
  int status = 0;
  waitpid(synth, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "load_bench: scanrig synth failed: %s\n",
                 slurp(dir / "synth.log").c_str());
    return 1;
  }
  const std::string scan = slurp(dir / "subject" / "scan.drc");
  const std::string landmarks = slurp(dir / "subject" / "landmarks.json");
  const pid_t server = spawn({SCANRIG_SERVER_EXE, "--data", (dir / "data").string(), "--listen",
                              "127.0.0.1:0", "--workers", "2", "--worker-exe", SCANRIG_WORKER_EXE,
                              "--runner-exe", SCANRIG_RUNNER_EXE, "--log-level", "warn"},
                             dir / "server.log");
  for (int i = 0; i < 3000 && !fs::exists(dir / "data" / "server.addr"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::string address = trimmed(slurp(dir / "data" / "server.addr"));
  const std::string token = trimmed(slurp(dir / "data" / "client.token"));
  if (address.empty() || token.empty()) {
    std::fprintf(stderr, "load_bench: the front end did not start: %s\n",
                 slurp(dir / "server.log").c_str());
    kill(server, SIGKILL);
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));  // workers up, first template build
  const long rss_start = rss_kib(server);
  Tally tally;
  const auto end = Steady::now() + std::chrono::seconds(seconds);
  std::vector<std::thread> threads;
  for (int i = 0; i < clients; ++i) {
    threads.emplace_back(client_loop, address, token, scan, landmarks, end, std::ref(tally), i);
  }
  // The RSS once the load has warmed the front end up (connections, buffers, threads), to
  // tell growth from warm-up.
  long rss_warm = -1;
  std::thread sampler([&] {
    std::this_thread::sleep_for(std::chrono::seconds(std::min(10, seconds / 2)));
    rss_warm = rss_kib(server);
  });
  for (auto& t : threads) t.join();
  sampler.join();
  const long rss_end = rss_kib(server);
  kill(server, SIGTERM);
  waitpid(server, &status, 0);

  std::printf(
      "load_bench: %d clients for %d s against scanrig-server --workers 2, a %d-triangle "
      "subject (%zu-byte scan), %u hardware threads\n\n",
      clients, seconds, triangles, scan.size(), std::thread::hardware_concurrency());
  std::printf("| call      | status               |    calls |\n|---|---|---:|\n");
  print_codes("SubmitJob", tally.submit_codes);
  print_codes("GetJob", tally.get_codes);
  std::printf("\n| latency, ms | p50 | p99 | max |\n|---|---:|---:|---:|\n");
  std::printf("| SubmitJob | %.1f | %.1f | %.1f |\n", percentile(tally.submit_ms, 0.5),
              percentile(tally.submit_ms, 0.99), percentile(tally.submit_ms, 1.0));
  std::printf("| GetJob | %.1f | %.1f | %.1f |\n", percentile(tally.get_ms, 0.5),
              percentile(tally.get_ms, 0.99), percentile(tally.get_ms, 1.0));
  std::printf("\njobs finished: %ld (%ld SUCCEEDED)\n", tally.jobs_done, tally.jobs_succeeded);
  std::printf(
      "front end RSS: %.1f MiB idle at start, %.1f MiB after %d s of load, %.1f MiB at the end "
      "(%+.1f %% over the loaded run)\n",
      rss_start / 1024.0, rss_warm / 1024.0, std::min(10, seconds / 2), rss_end / 1024.0,
      100.0 * (rss_end - rss_warm) / std::max(1L, rss_warm));
  std::error_code ec;
  fs::remove_all(dir, ec);
  return 0;
}
