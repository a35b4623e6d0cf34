// The queue's throughput through the front end, on each job store: jobs per second of
// submit -> lease -> complete with a no-op job runner (the bench's worker threads lease a job
// and complete it at once, with no artifacts), through one front end on SQLite, one on
// PostgreSQL and two on one PostgreSQL database; then GetJob latency with 100k jobs stored.
// In-process front ends (the real gRPC services and stores) and clients over TCP on 127.0.0.1,
// all on this machine. PostgreSQL is a server the bench starts (initdb + pg_ctl in /tmp, as the
// tests do) with fsync on, or the one --database names. Prints a table; not a test.
//
//   build/tests/bench/queue_bench [--seconds 10] [--clients 8] [--workers 8]
//                                 [--get-jobs 100000] [--database CONNINFO] [--fsync 0|1]
//                                 [--only sqlite|pg1|pg2|get]
#include <libpq-fe.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_rpc.h"
#include "proto/rpc_util.h"
#include "scanrig/v1/job_service.grpc.pb.h"
#include "scanrig/v1/worker_service.grpc.pb.h"
#include "server/config.h"
#include "server/front_end.h"
#include "server/pg_job_store.h"
#include "server/sqlite_job_store.h"
#include "support/throwaway_postgres.h"

namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using namespace scanrig::service;
using namespace scanrig::bench;

struct Settings {
  int seconds = 10;
  int clients = 8;  ///< submitting threads, spread over the front ends
  int workers = 8;  ///< leasing threads, spread over the front ends
  int get_jobs = 100'000;
  std::string database;  ///< "" = a throwaway server
  bool fsync = true;
  std::string only;  ///< "" = every row; else one of sqlite, pg1, pg2, get
};

ServerConfig base_config(const fs::path& dir, const std::string& database) {
  ServerConfig c;
  c.listen = "127.0.0.1:0";
  c.data_dir = dir.string();
  c.database = database;
  c.tokens = {{kClient, "bench", Role::kClient}, {kWorker, "workers", Role::kWorker}};
  c.limits.max_concurrent_uploads_per_tenant = 64;
  c.queue.lease_ttl_ms = 60'000;
  return c;
}

struct Front {
  std::unique_ptr<FrontEnd> fe;
  std::unique_ptr<v1::JobService::Stub> jobs;
  std::unique_ptr<v1::WorkerService::Stub> workers;
};

Front start_front(const ServerConfig& config) {
  auto fe = FrontEnd::start(config);
  if (!fe.ok()) {
    std::fprintf(stderr, "queue_bench: %s\n", std::string(fe.status().message()).c_str());
    std::exit(1);
  }
  Front f;
  f.jobs = v1::JobService::NewStub(scanrig::rpc::make_channel((*fe)->address()));
  f.workers = v1::WorkerService::NewStub(scanrig::rpc::make_channel((*fe)->worker_address()));
  f.fe = std::move(*fe);
  return f;
}

struct Throughput {
  double jobs_per_s = 0, submits_per_s = 0;
  std::vector<double> submit_ms, lease_ms, complete_ms;
  int64_t errors = 0;
};

// Clients submit and workers lease and complete, spread round robin over `fronts`, for a
// warm-up second and then `seconds`; jobs counted are those completed within the window.
Throughput run_throughput(std::vector<Front>& fronts, const Settings& s) {
  std::atomic<bool> measuring{false}, stop{false};
  std::atomic<int64_t> completed{0}, submitted{0}, errors{0};
  std::mutex mutex;
  Throughput out;
  std::vector<std::thread> threads;
  for (int c = 0; c < s.clients; ++c) {
    threads.emplace_back([&, c] {
      Front& f = fronts[static_cast<size_t>(c) % fronts.size()];
      std::mt19937_64 rng(static_cast<uint64_t>(c) + 1);
      const std::string scan = random_scan(1024, rng);  // one per client: a deduplicated upload
      std::vector<double> ms;
      while (!stop) {
        v1::SubmitJobResponse r;
        const auto t = Steady::now();
        const grpc::Status st = submit(*f.jobs, scan, "", &r);
        if (!st.ok()) {
          ++errors;
          continue;
        }
        if (measuring) {
          ms.push_back(ms_since(t));
          ++submitted;
        }
      }
      std::lock_guard lock(mutex);
      out.submit_ms.insert(out.submit_ms.end(), ms.begin(), ms.end());
    });
  }
  for (int w = 0; w < s.workers; ++w) {
    threads.emplace_back([&, w] {
      Front& f = fronts[static_cast<size_t>(w) % fronts.size()];
      std::vector<double> lease_ms, complete_ms;
      const std::string id = "bench-worker-" + std::to_string(w);
      while (!stop) {
        grpc::ClientContext lease_ctx;
        prepare(lease_ctx, kWorker, 10);
        v1::LeaseRequest req;
        req.set_worker_id(id);
        req.set_wait_ms(1000);
        v1::LeaseResponse lease;
        auto t = Steady::now();
        if (!f.workers->Lease(&lease_ctx, req, &lease).ok()) {
          ++errors;
          continue;
        }
        const double leased_in = ms_since(t);
        if (lease.job_id().empty()) continue;
        grpc::ClientContext done_ctx;
        prepare(done_ctx, kWorker, 10);
        v1::CompleteRequest done;
        done.set_job_id(lease.job_id());
        done.set_lease_token(lease.lease_token());
        v1::CompleteResponse resp;
        t = Steady::now();
        if (!f.workers->Complete(&done_ctx, done, &resp).ok()) {
          ++errors;
          continue;
        }
        if (measuring) {
          lease_ms.push_back(leased_in);
          complete_ms.push_back(ms_since(t));
          ++completed;
        }
      }
      std::lock_guard lock(mutex);
      out.lease_ms.insert(out.lease_ms.end(), lease_ms.begin(), lease_ms.end());
      out.complete_ms.insert(out.complete_ms.end(), complete_ms.begin(), complete_ms.end());
    });
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  measuring = true;
  const auto t0 = Steady::now();
  std::this_thread::sleep_for(std::chrono::seconds(s.seconds));
  measuring = false;
  const double window_s = ms_since(t0) / 1000.0;
  stop = true;
  for (auto& t : threads) t.join();
  out.jobs_per_s = static_cast<double>(completed.load()) / window_s;
  out.submits_per_s = static_cast<double>(submitted.load()) / window_s;
  out.errors = errors.load();
  return out;
}

void print_throughput(const std::string& name, const Throughput& t) {
  std::printf("%-30s %9.0f %9.0f %8.2f %8.2f %8.2f %8.2f %8.2f %8.2f %6lld\n", name.c_str(),
              t.jobs_per_s, t.submits_per_s, percentile(t.submit_ms, 0.5),
              percentile(t.submit_ms, 0.99), percentile(t.lease_ms, 0.5),
              percentile(t.lease_ms, 0.99), percentile(t.complete_ms, 0.5),
              percentile(t.complete_ms, 0.99), static_cast<long long>(t.errors));
}

// `n` copies of `job_id`'s row under fresh ids, in one transaction, behind the job store's
// back (100k submits through the API would take minutes of fsyncs): the table GetJob reads.
bool fill_sqlite(const fs::path& db_path, const std::string& job_id, int n) {
  sqlite3* db = nullptr;
  if (sqlite3_open(db_path.c_str(), &db) != SQLITE_OK) return false;
  bool ok = sqlite3_exec(db, "BEGIN; CREATE TEMP TABLE tpl AS SELECT * FROM jobs WHERE id = 'X';",
                         nullptr, nullptr, nullptr) == SQLITE_OK;
  const std::string copy = "DELETE FROM tpl; INSERT INTO tpl SELECT * FROM jobs WHERE id = '" +
                           job_id + "'; UPDATE tpl SET seq = NULL;";
  ok = ok && sqlite3_exec(db, copy.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_stmt* rename = nullptr;
  sqlite3_stmt* insert = nullptr;
  ok = ok && sqlite3_prepare_v2(db, "UPDATE tpl SET id = ?1", -1, &rename, nullptr) == SQLITE_OK;
  ok = ok && sqlite3_prepare_v2(db, "INSERT INTO jobs SELECT * FROM tpl", -1, &insert, nullptr) ==
                 SQLITE_OK;
  for (int i = 0; ok && i < n; ++i) {
    const std::string id = "fill-" + std::to_string(i);
    sqlite3_bind_text(rename, 1, id.c_str(), -1, SQLITE_TRANSIENT);
    ok = sqlite3_step(rename) == SQLITE_DONE && sqlite3_step(insert) == SQLITE_DONE;
    sqlite3_reset(rename);
    sqlite3_reset(insert);
  }
  sqlite3_finalize(rename);
  sqlite3_finalize(insert);
  ok = ok && sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  return ok;
}

bool fill_postgres(const std::string& conninfo, const std::string& job_id, int n) {
  PGconn* c = PQconnectdb(conninfo.c_str());
  // jsonb_populate_record: the template row with seq and id replaced, n times.
  const std::string sql =
      "INSERT INTO jobs SELECT (jsonb_populate_record(t, jsonb_build_object('seq', "
      "nextval('jobs_seq_seq'), 'id', 'fill-' || g))).* FROM jobs t, generate_series(1, " +
      std::to_string(n) + ") g WHERE t.id = '" + job_id + "'";
  PGresult* r = PQexec(c, sql.c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  if (!ok) std::fprintf(stderr, "fill: %s\n", PQerrorMessage(c));
  PQclear(r);
  r = PQexec(c, "ANALYZE jobs");
  PQclear(r);
  PQfinish(c);
  return ok;
}

// GetJob of random ids among `n` + 1 stored jobs, through one front end.
std::vector<double> get_job_latency(Front& f, int n, std::mt19937_64& rng) {
  std::vector<double> ms;
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int i = 0; i < 3000; ++i) {
    v1::GetJobRequest req;
    req.set_job_id("fill-" + std::to_string(pick(rng) + 1));
    v1::Job job;
    grpc::ClientContext ctx;
    prepare(ctx, kClient, 10);
    const auto t = Steady::now();
    const grpc::Status st = f.jobs->GetJob(&ctx, req, &job);
    if (!st.ok()) {
      std::fprintf(stderr, "GetJob: %s\n", st.error_message().c_str());
      std::exit(1);
    }
    if (i >= 200) ms.push_back(ms_since(t));  // the first ones warm the caches
  }
  return ms;
}

std::string first_job(Front& f, std::mt19937_64& rng) {
  v1::SubmitJobResponse r;
  if (!submit(*f.jobs, random_scan(1024, rng), "", &r).ok()) std::exit(1);
  return r.job().job_id();
}

}  // namespace

int main(int argc, char** argv) {
  Settings s;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const char* v = argv[i + 1];
    if (flag == "--seconds") s.seconds = std::atoi(v);
    if (flag == "--clients") s.clients = std::atoi(v);
    if (flag == "--workers") s.workers = std::atoi(v);
    if (flag == "--get-jobs") s.get_jobs = std::atoi(v);
    if (flag == "--database") s.database = v;
    if (flag == "--fsync") s.fsync = std::atoi(v) != 0;
    if (flag == "--only") s.only = v;
  }
  spdlog::set_level(spdlog::level::warn);  // the front end logs every lease and completion
  auto& pg = scanrig::testing::ThrowawayPostgres::shared();
  auto fresh_database = [&]() -> std::string {
    if (!s.database.empty()) return s.database;
    if (!pg.ok()) {
      std::fprintf(stderr, "queue_bench: %s\n", pg.why().c_str());
      std::exit(1);
    }
    return pg.conninfo(pg.create_database());
  };
  if (s.database.empty() && pg.ok() && !pg.set_fsync(s.fsync)) {
    std::fprintf(stderr, "queue_bench: cannot restart PostgreSQL with fsync=%d\n", s.fsync);
    return 1;
  }
  const fs::path root = fs::temp_directory_path() / ("scanrig-queue-bench-" + random_hex(4));
  std::printf(
      "queue_bench: %d s per row after 1 s of warm-up, %d client and %d worker threads, 1 KiB "
      "scans (one per client, deduplicated), PostgreSQL %s fsync=%s, SQLite synchronous=FULL, "
      "%u hardware threads\n\n",
      s.seconds, s.clients, s.workers, s.database.empty() ? "throwaway" : "given",
      s.fsync ? "on" : "off", std::thread::hardware_concurrency());
  std::printf("%-30s %9s %9s %8s %8s %8s %8s %8s %8s %6s\n", "submit->lease->complete", "jobs/s",
              "submit/s", "sub p50", "sub p99", "lse p50", "lse p99", "cpl p50", "cpl p99",
              "errors");

  auto wanted = [&](const std::string& row) { return s.only.empty() || s.only == row; };
  if (wanted("sqlite")) {
    std::vector<Front> fronts;
    fronts.push_back(start_front(base_config(root / "sqlite", "")));
    print_throughput("SQLite, 1 front end", run_throughput(fronts, s));
  }
  for (int n : {1, 2}) {
    if (!wanted("pg" + std::to_string(n))) continue;
    const std::string db = fresh_database();
    std::vector<Front> fronts;
    for (int i = 0; i < n; ++i) {
      ServerConfig c = base_config(root / ("pg" + std::to_string(n) + "-" + std::to_string(i)), db);
      c.blob_dir = (root / ("pg" + std::to_string(n) + "-blobs")).string();
      fronts.push_back(start_front(c));
    }
    print_throughput("PostgreSQL, " + std::to_string(n) + " front end" + (n > 1 ? "s" : ""),
                     run_throughput(fronts, s));
  }

  std::error_code ec;
  if (!wanted("get")) {
    fs::remove_all(root, ec);
    return 0;
  }
  std::printf("\n%-30s %9s %9s %9s\n", "GetJob, one client", "p50 ms", "p99 ms", "n");
  std::mt19937_64 rng(7);
  {
    const fs::path dir = root / "sqlite-get";
    std::string id;
    {
      Front f = start_front(base_config(dir, ""));
      id = first_job(f, rng);
    }
    if (!fill_sqlite(dir / "jobs.db", id, s.get_jobs)) {
      std::fprintf(stderr, "queue_bench: filling SQLite failed\n");
      return 1;
    }
    Front f = start_front(base_config(dir, ""));
    const auto ms = get_job_latency(f, s.get_jobs, rng);
    std::printf("%-30s %9.3f %9.3f %9zu\n",
                ("SQLite, " + std::to_string(s.get_jobs + 1) + " jobs").c_str(),
                percentile(ms, 0.5), percentile(ms, 0.99), ms.size());
  }
  {
    const std::string db = fresh_database();
    Front f = start_front(base_config(root / "pg-get", db));
    const std::string id = first_job(f, rng);
    if (!fill_postgres(db, id, s.get_jobs)) return 1;
    const auto ms = get_job_latency(f, s.get_jobs, rng);
    std::printf("%-30s %9.3f %9.3f %9zu\n",
                ("PostgreSQL, " + std::to_string(s.get_jobs + 1) + " jobs").c_str(),
                percentile(ms, 0.5), percentile(ms, 0.99), ms.size());
  }
  fs::remove_all(root, ec);
  return 0;
}
