// The service's speed over loopback: upload throughput of a 64 MiB scan, submit-to-lease
// latency, and GetJob latency with 1000 queued jobs. An in-process front end (the real gRPC
// services, SQLite with synchronous=FULL, the blob store on the temp folder's disk) and clients
// over TCP on 127.0.0.1. Prints a table; not a test.
//
//   build/tests/bench/service_bench [--upload-mib 64] [--jobs 1000]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_rpc.h"
#include "proto/contract/sha256.h"
#include "proto/rpc_util.h"
#include "scanrig/v1/job_service.grpc.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "server/config.h"
#include "server/front_end.h"

namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using namespace scanrig::service;
using namespace scanrig::bench;

}  // namespace

int main(int argc, char** argv) {
  int upload_mib = 64, jobs = 1000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--upload-mib") == 0) upload_mib = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--jobs") == 0) jobs = std::atoi(argv[i + 1]);
  }
  const fs::path dir = fs::temp_directory_path() / ("scanrig-service-bench-" + random_hex(4));
  ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.data_dir = dir.string();
  config.tokens = {{kClient, "bench", Role::kClient}, {kWorker, "workers", Role::kWorker}};
  config.limits.max_concurrent_uploads_per_tenant = 16;
  auto fe = FrontEnd::start(config);
  if (!fe.ok()) {
    std::fprintf(stderr, "service_bench: %s\n", std::string(fe.status().message()).c_str());
    return 1;
  }
  auto channel = scanrig::rpc::make_channel((*fe)->address());
  auto jobs_stub = v1::JobService::NewStub(channel);
  auto worker_stub =
      v1::WorkerService::NewStub(scanrig::rpc::make_channel((*fe)->worker_address()));
  std::mt19937_64 rng(1);

  std::printf("service_bench: front end %s, data in %s\n\n", (*fe)->address().c_str(), dir.c_str());
  std::printf("%-44s %12s %12s %12s\n", "measure", "p50", "p99 / best", "n");

  // 1. Upload throughput.
  std::vector<double> mib_per_s;
  for (int rep = 0; rep < 3; ++rep) {
    const std::string scan = random_scan(static_cast<size_t>(upload_mib) << 20, rng);
    const auto t = Steady::now();
    v1::SubmitJobResponse r;
    const grpc::Status st = submit(*jobs_stub, scan, "upload-" + std::to_string(rep), &r);
    const double ms = ms_since(t);
    if (!st.ok()) {
      std::fprintf(stderr, "upload failed: %s\n", st.error_message().c_str());
      return 1;
    }
    mib_per_s.push_back(upload_mib / (ms / 1000.0));
  }
  std::printf(
      "%-44s %9.1f MiB/s %6.1f MiB/s %12zu\n",
      ("upload " + std::to_string(upload_mib) + " MiB scan (SubmitJob, 1 MiB chunks)").c_str(),
      percentile(mib_per_s, 0.5), *std::max_element(mib_per_s.begin(), mib_per_s.end()),
      mib_per_s.size());

  // Drain the queue of the upload jobs so the latency runs see an empty queue.
  auto lease_one = [&](int wait_ms) {
    grpc::ClientContext ctx;
    prepare(ctx, kWorker, 30);
    v1::LeaseRequest req;
    req.set_worker_id("bench");
    req.set_wait_ms(wait_ms);
    v1::LeaseResponse resp;
    worker_stub->Lease(&ctx, req, &resp);
    return resp;
  };
  while (!lease_one(0).job_id().empty()) {
  }

  // 2. Submit-to-lease: a worker long-polls; the time from the submit's acknowledgement to the
  // lease arriving at the worker.
  std::vector<double> latency;
  for (int i = 0; i < 50; ++i) {
    Steady::time_point acked;
    std::atomic<bool> have_ack{false};
    double got = 0;
    std::thread worker([&] {
      const v1::LeaseResponse r = lease_one(10'000);
      const auto now = Steady::now();
      while (!have_ack.load()) std::this_thread::yield();
      if (!r.job_id().empty()) got = std::chrono::duration<double, std::milli>(now - acked).count();
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the worker is waiting
    const std::string scan = random_scan(4096, rng);
    v1::SubmitJobResponse r;
    const grpc::Status st = submit(*jobs_stub, scan, "lat-" + std::to_string(i), &r);
    acked = Steady::now();
    have_ack = true;
    worker.join();
    if (!st.ok()) return 1;
    // The lease can arrive before the client has read its acknowledgement: count that as 0.
    latency.push_back(std::max(got, 0.0));
  }
  std::printf("%-44s %9.2f ms %9.2f ms %12zu\n", "submit acknowledged -> worker holds the lease",
              percentile(latency, 0.5), percentile(latency, 0.99), latency.size());

  // 3. GetJob with `jobs` queued jobs.
  std::vector<std::string> ids;
  const auto t_fill = Steady::now();
  for (int i = 0; i < jobs; ++i) {
    v1::SubmitJobResponse r;
    if (!submit(*jobs_stub, random_scan(1024, rng), "q-" + std::to_string(i), &r).ok()) return 1;
    ids.push_back(r.job().job_id());
  }
  const double fill_ms = ms_since(t_fill);
  std::printf("%-44s %9.2f ms %12s %12d\n", "small submit (1 KiB, fsync'd commit), mean",
              fill_ms / jobs, "", jobs);
  std::vector<double> get_ms;
  std::uniform_int_distribution<size_t> pick(0, ids.size() - 1);
  for (int i = 0; i < 2000; ++i) {
    v1::GetJobRequest req;
    req.set_job_id(ids[pick(rng)]);
    v1::Job job;
    grpc::ClientContext ctx;
    prepare(ctx, kClient, 10);
    const auto t = Steady::now();
    if (!jobs_stub->GetJob(&ctx, req, &job).ok()) return 1;
    get_ms.push_back(ms_since(t));
  }
  std::printf("%-44s %9.3f ms %9.3f ms %12zu\n",
              ("GetJob with " + std::to_string(jobs) + " queued jobs").c_str(),
              percentile(get_ms, 0.5), percentile(get_ms, 0.99), get_ms.size());

  (*fe)->drain();
  std::error_code ec;
  fs::remove_all(dir, ec);
  return 0;
}
