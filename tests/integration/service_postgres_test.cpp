// Two front ends on one PostgreSQL queue (server/pg_job_store.h) with real processes on
// 127.0.0.1: a real PostgreSQL server started by the test (support/throwaway_postgres.h), two
// scanrig-server processes sharing its database and one blob folder, workers on each.
#include <gtest/gtest.h>
#include <signal.h>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"
#include "server/pg_blob_store.h"
#include "server/pg_job_store.h"
#include "support/throwaway_postgres.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

// A fresh database on the test process's PostgreSQL server and a blob folder for front ends
// to share; the folder is removed with it, however the test ends.
struct SharedQueue {
  SharedQueue() {
    auto& pg = ThrowawayPostgres::shared();
    if (!pg.ok()) {
      skip = pg.why();
      return;
    }
    conninfo = pg.conninfo(pg.create_database());
    blobs = fs::temp_directory_path() / ("scanrig-shared-blobs-" + service::random_hex(4));
    options.pipeline_until = "decode";
    options.database = conninfo;
    options.blob_dir = blobs.string();
  }
  ~SharedQueue() {
    std::error_code ec;
    if (!blobs.empty()) fs::remove_all(blobs, ec);
  }
  SharedQueue(const SharedQueue&) = delete;
  SharedQueue& operator=(const SharedQueue&) = delete;

  std::string skip;
  ClusterOptions options;
  fs::path blobs;
  std::string conninfo;
};

// grpc.health.v1.Health/Check of the whole server, by hand (an empty request; the response's
// field 1 is the status: 1 SERVING, 2 NOT_SERVING); -1 if the call failed.
int health_status(const std::string& address) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::ByteBuffer request, response;
  grpc::Slice empty;
  request = grpc::ByteBuffer(&empty, 1);
  std::mutex mutex;
  std::condition_variable done_cv;
  bool done = false;
  grpc::Status status;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) {
                   std::lock_guard lock(mutex);
                   status = s;
                   done = true;
                   done_cv.notify_all();
                 });
  std::unique_lock lock(mutex);
  done_cv.wait(lock, [&] { return done; });
  if (!status.ok()) return -1;
  std::vector<grpc::Slice> slices;
  if (!response.Dump(&slices).ok()) return -1;
  std::string bytes;
  for (const auto& sl : slices) bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  return bytes.size() == 2 && bytes[0] == 0x08 ? bytes[1] : 0;
}

// Polls the health of `address` until it is `want` or about 10 s pass.
bool health_becomes(const std::string& address, int want) {
  for (int i = 0; i < 100; ++i) {
    if (health_status(address) == want) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

int succeeded_once(service::PgJobStore& store, const std::string& id) {
  auto log = store.transitions(service::JobId(id));
  EXPECT_TRUE(log.ok());
  int n = 0;
  for (const auto& t : *log) n += t.to == service::JobState::kSucceeded ? 1 : 0;
  return n;
}

// Waits for every job through `front`; each must be SUCCEEDED, by exactly one transition.
void expect_each_succeeded_once(const Cluster& front, const std::vector<std::string>& ids,
                                const std::string& conninfo) {
  const std::vector<v1::Job> done = front.wait_terminal(ids, 300);
  ASSERT_EQ(done.size(), ids.size());
  for (const v1::Job& job : done) {
    EXPECT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED)
        << job.job_id() << ": " << job.error().message();
  }
  service::PgJobStore store;
  ASSERT_TRUE(store.open(conninfo).ok());
  for (const std::string& id : ids) EXPECT_EQ(succeeded_once(store, id), 1) << id;
}

// `scanrig fetch` of a job's artifacts through `front`: each file matches its digest.
void fetch_and_verify(Cluster& front, const std::string& id) {
  const std::string out = front.dir() + "/fetched-" + id;
  const CliResult f = front.cli({"fetch", id, "--out", out});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const v1::Job job = front.get_job(id);
  ASSERT_GT(job.artifacts_size(), 0);
  for (const auto& artifact : job.artifacts()) {
    auto digest = service::sha256_of_file((fs::path(out) / artifact.name()).string());
    ASSERT_TRUE(digest.ok()) << artifact.name();
    EXPECT_EQ(digest->value(), artifact.sha256()) << artifact.name() << " verifies";
  }
}

// 40 jobs submitted alternately through two front ends, run by two workers on each: every one
// SUCCEEDED exactly once, and artifacts accepted through one are fetched through the other.
TEST(ServicePostgres, TwoFrontEndsFourWorkersFortyJobsEachSucceedOnce) {
  SharedQueue q;
  if (!q.skip.empty()) GTEST_SKIP() << q.skip;
  const Subject& subject = small_subject();
  Cluster a(q.options), b(q.options);
  a.start_server();
  b.start_server();
  for (int i = 0; i < 2; ++i) {
    a.start_worker(i);
    b.start_worker(i);
  }
  std::vector<std::string> ids;
  for (int i = 0; i < 40; ++i) {
    Cluster& front = i % 2 == 0 ? a : b;
    const CliResult r = front.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
  }
  expect_each_succeeded_once(a, ids, q.conninfo);
  for (int i = 0; i < 4; ++i) {
    // Through the front end that did not accept it.
    fetch_and_verify(i % 2 == 0 ? b : a, ids[static_cast<size_t>(i)]);
  }
}

// Blobs in PostgreSQL and no folder shared: every scan is uploaded through front end A and
// fetched by the workers through front end B (they talk to B only), and the artifacts they
// upload through B are downloaded through A and verify. Neither front end's folder holds a blob.
TEST(ServicePostgres, BlobsInPostgresCrossFrontEnds) {
  SharedQueue q;
  if (!q.skip.empty()) GTEST_SKIP() << q.skip;
  q.options.blob_dir.clear();
  q.options.blob_store = "postgres";
  const Subject& subject = small_subject();
  Cluster a(q.options), b(q.options);
  a.start_server();
  b.start_server();
  b.start_worker(0);
  b.start_worker(1);
  std::vector<std::string> ids;
  for (int i = 0; i < 6; ++i) {
    const CliResult r = a.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
  }
  expect_each_succeeded_once(a, ids, q.conninfo);
  for (const std::string& id : ids) fetch_and_verify(a, id);
  EXPECT_EQ(a.blob_count(), 0) << "no blob in front end A's folder";
  EXPECT_EQ(b.blob_count(), 0) << "no blob in front end B's folder";
  service::PgBlobStore blobs;
  ASSERT_TRUE(blobs.connect(q.conninfo).ok());
  EXPECT_GT(blobs.count_blobs(), 1) << "the scan and the artifacts are in the database";
  EXPECT_EQ(blobs.count_temporary(), 0) << "no upload left chunks behind";
}

// One front end SIGKILLed mid-run: the other goes on taking and running jobs, the jobs the
// dead one's workers held are rescued by the survivor's lease sweep, nothing acknowledged is
// lost or doubled, and the killed one restarts and serves.
TEST(ServicePostgres, AFrontEndKilledMidRunLosesAndDoublesNothing) {
  SharedQueue q;
  if (!q.skip.empty()) GTEST_SKIP() << q.skip;
  const Subject& subject = small_subject();
  Cluster a(q.options), b(q.options);
  a.start_server();
  b.start_server();
  a.start_worker(0);
  b.start_worker(0);
  std::vector<std::string> ids;
  auto submit = [&](Cluster& front) {
    const CliResult r = front.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
  };
  for (int i = 0; i < 10; ++i) submit(i % 2 == 0 ? a : b);
  a.stop_server(SIGKILL);
  a.kill_worker(0);  // its worker has no other front end to turn to yet
  for (int i = 0; i < 10; ++i) submit(b);
  a.start_server();
  a.start_worker(0);
  submit(a);
  expect_each_succeeded_once(b, ids, q.conninfo);
}

// Clients and workers given a target naming both front ends: with one SIGKILLed mid-run,
// submits, watches and the workers' leases, heartbeats and completions go on through the
// other, and every job SUCCEEDS once.
TEST(ServicePostgres, ClientsAndWorkersNamingBothFrontEndsCarryOnWhenOneDies) {
  SharedQueue q;
  if (!q.skip.empty()) GTEST_SKIP() << q.skip;
  const Subject& subject = small_subject();
  Cluster a(q.options), b(q.options);
  a.start_server();
  b.start_server();
  const std::string clients = "ipv4:" + a.address() + "," + b.address();
  const std::string workers = "ipv4:" + a.worker_address() + "," + b.worker_address();
  a.start_worker(0, {"--server", workers});
  a.start_worker(1, {"--server", workers});
  std::vector<std::string> ids;
  auto submit = [&] {
    const CliResult r =
        a.cli({"submit", "--server", clients, subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
  };
  for (int i = 0; i < 8; ++i) submit();
  ASSERT_EQ(a.stop_server(SIGKILL), 128 + SIGKILL);
  for (int i = 0; i < 8; ++i) submit();
  expect_each_succeeded_once(b, ids, q.conninfo);
  EXPECT_TRUE(Cluster::process_alive(a.worker_pid(0)) && Cluster::process_alive(a.worker_pid(1)))
      << "the workers outlived the front end they were started beside";
}

// PostgreSQL stopped with `pg_ctl stop -m immediate` mid-run and started again: the front end
// reports NOT_SERVING while it is down and calls fail with UNAVAILABLE (no crash, no wrong
// answer); after the restart it serves again and every acknowledged job completes.
TEST(ServicePostgres, DatabaseDownMeansNotServingThenEveryAcknowledgedJobCompletes) {
  SharedQueue q;
  if (!q.skip.empty()) GTEST_SKIP() << q.skip;
  const Subject& subject = small_subject();
  Cluster a(q.options);
  a.start_server();
  a.start_worker(0);
  EXPECT_TRUE(health_becomes(a.address(), 1)) << "SERVING at start";
  std::vector<std::string> ids;
  for (int i = 0; i < 6; ++i) {
    const CliResult r = a.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
  }
  auto& pg = ThrowawayPostgres::shared();
  ASSERT_TRUE(pg.stop("immediate"));
  EXPECT_TRUE(health_becomes(a.address(), 2)) << "NOT_SERVING while the database is down";
  EXPECT_TRUE(health_becomes(a.worker_address(), 2)) << "on the worker port too";
  const CliResult down = a.cli({"status", ids.front()});
  EXPECT_NE(down.exit_code, 0);
  EXPECT_NE(down.err.find("UNAVAILABLE"), std::string::npos) << down.out << down.err;
  EXPECT_TRUE(Cluster::process_alive(a.server_pid()));
  ASSERT_TRUE(pg.start());
  EXPECT_TRUE(health_becomes(a.address(), 1)) << "SERVING again after the restart";
  expect_each_succeeded_once(a, ids, q.conninfo);
}

}  // namespace
}  // namespace scanrig::testing
