// The front end's storage with real processes: quotas refuse an upload before it is stored,
// a full disk (the front end's RLIMIT_FSIZE) leaves no partial blob and no job, and the
// retention sweep and blob collector run beside live jobs without taking what they need, and an
// operator's erasure of a tenant's files takes only what is that tenant's alone
// (server/storage_budget.h, server/retention.h).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "integration/service_cluster.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

int64_t job_count(const Cluster& c) {
  auto stub = c.job_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, c.operator_token());
  v1::ListJobsRequest req;
  req.set_page_size(1000);
  v1::ListJobsResponse resp;
  EXPECT_TRUE(stub->ListJobs(&ctx, req, &resp).ok());
  return resp.jobs_size();
}

// A file that passes the CLI's Draco preamble check, of `bytes` bytes (the front end stores
// scans without decoding them).
std::string draco_like_file(const Cluster& c, const std::string& name, size_t bytes, char fill) {
  std::string content = "DRACO";
  content.resize(bytes, fill);
  const std::string path = c.dir() + "/" + name;
  std::ofstream(path, std::ios::binary) << content;
  return path;
}

TEST(ServiceStorage, TenantQuotaRefusesAnUploadBeforeItIsStored) {
  const Subject& subject = small_subject();
  const int64_t scan_bytes = static_cast<int64_t>(fs::file_size(subject.scan));
  ClusterOptions o;
  o.max_stored_bytes_per_tenant = scan_bytes * 3 / 2;
  Cluster c(o);
  c.start_server();
  const CliResult first = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const CliResult second = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  EXPECT_EQ(second.exit_code, 1) << "a second job of the same size passes the tenant's quota";
  EXPECT_NE(second.err.find("RESOURCE_EXHAUSTED"), std::string::npos) << second.err;
  EXPECT_NE(second.err.find("max_stored_bytes_per_tenant"), std::string::npos) << second.err;
  EXPECT_EQ(job_count(c), 1) << "no job was made of the refused upload";
  EXPECT_EQ(c.temp_blob_count(), 0) << "nothing partial was left";
  const CliResult other =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks}, c.other_tenant_token());
  EXPECT_EQ(other.exit_code, 0) << "another tenant has a quota of its own: " << other.err;
}

TEST(ServiceStorage, TotalQuotaRefusesAnUploadBeforeItIsStored) {
  const Subject& subject = small_subject();
  const int64_t scan_bytes = static_cast<int64_t>(fs::file_size(subject.scan));
  ClusterOptions o;
  o.max_stored_bytes = scan_bytes * 3 / 2;
  Cluster c(o);
  c.start_server();
  ASSERT_EQ(c.cli({"submit", subject.scan, "--landmarks", subject.landmarks}).exit_code, 0);
  const std::string other_scan =
      draco_like_file(c, "other.drc", static_cast<size_t>(scan_bytes), 'y');
  const CliResult refused =
      c.cli({"submit", other_scan, "--landmarks", subject.landmarks}, c.other_tenant_token());
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("limits.max_stored_bytes)"), std::string::npos) << refused.err;
  EXPECT_EQ(c.blob_count(), 1) << "only the first scan is stored";
  EXPECT_EQ(c.temp_blob_count(), 0);
  EXPECT_EQ(job_count(c), 1);
}

// The blob folder's disk fills up (the front end runs under a 2 MiB RLIMIT_FSIZE): a 3 MiB
// upload is refused before its bytes are taken, no partial blob or job is left, and the front
// end serves on.
TEST(ServiceStorage, FullDiskLeavesNoPartialBlobAndNoJob) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.server_file_size_limit = 2 << 20;
  Cluster c(o);
  c.start_server();
  const std::string big = draco_like_file(c, "big.drc", 3 << 20, 'x');
  const CliResult r = c.cli({"submit", big, "--landmarks", subject.landmarks});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("RESOURCE_EXHAUSTED"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("file size limit"), std::string::npos) << r.err;
  EXPECT_EQ(c.blob_count(), 0) << "no blob was stored";
  EXPECT_EQ(c.temp_blob_count(), 0) << "no partial file was left";
  EXPECT_EQ(job_count(c), 0) << "no job points at a missing blob";
  EXPECT_TRUE(Cluster::process_alive(c.server_pid())) << "SIGXFSZ did not kill the front end";
  const CliResult fits = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  EXPECT_EQ(fits.exit_code, 0) << "a scan that fits is still taken: " << fits.err;
  EXPECT_EQ(c.blob_count(), 1);
}

// Jobs run while the retention sweep deletes every finished job's files at once and the
// collector takes whatever nothing keeps: every job still succeeds (a live job's scan and
// artifacts are never taken), a deleted job's artifacts are refused with the reason, and the
// blob folder ends empty.
TEST(ServiceStorage, RetentionAndCollectionBesideLiveJobs) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  o.retention_json = R"({"files_ms": 1, "sweep_interval_ms": 100, "blob_grace_ms": 1000})";
  Cluster c(o);
  c.start_server();
  c.start_worker(0);
  c.start_worker(1);
  std::vector<std::string> ids;
  for (int i = 0; i < 8; ++i) {
    const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ids.push_back(first_line(r.out));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  const std::vector<v1::Job> done = c.wait_terminal(ids, 120);
  for (const v1::Job& job : done) {
    EXPECT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED)
        << job.job_id() << ": " << job.error().code() << " " << job.error().message();
  }
  bool emptied = false;
  for (int i = 0; i < 100 && !emptied; ++i) {
    emptied = c.blob_count() == 0;
    if (!emptied) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(emptied) << c.blob_count() << " blob(s) left after every job's files expired";
  const CliResult f = c.cli({"fetch", ids.front(), "--out", c.dir() + "/fetched"});
  EXPECT_EQ(f.exit_code, 1);
  EXPECT_NE(f.err.find("were deleted (the retention policy"), std::string::npos) << f.err;
  EXPECT_EQ(c.stop_server(SIGTERM), 0);
  const std::string log = slurp(c.dir() + "/server.out") + slurp(c.dir() + "/server.log");
  EXPECT_NE(log.find("storage sweep:"), std::string::npos) << "the sweep reports what it did";
}

// An operator erases one tenant's files: its finished jobs' scans and artifacts go at once
// (the erasure collects itself here: no grace), a blob another job keeps stays, a job not
// finished is left and still runs, and a client may not ask.
TEST(ServiceStorage, OperatorErasesATenantsFilesAndNothingAnotherJobKeeps) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  o.retention_json = R"({"sweep_interval_ms": 600000, "blob_grace_ms": 0})";
  Cluster c(o);
  c.start_server();
  c.start_worker(0);
  auto submit = [&](const std::string& scan, const std::string& token) {
    const CliResult r = c.cli({"submit", scan, "--landmarks", subject.landmarks}, token);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return first_line(r.out);
  };
  const std::string a_done = submit(subject.scan, c.client_token());
  // A scan only this job names, which the pre-check refuses: a FAILED job's blob to erase.
  const std::string a_failed =
      submit(draco_like_file(c, "only-a.drc", 4096, 'a'), c.client_token());
  const std::string b_done = submit(subject.scan, c.other_tenant_token());
  const std::vector<v1::Job> done = c.wait_terminal({a_done, a_failed, b_done}, 120);
  ASSERT_EQ(done.size(), 3u);
  EXPECT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED) << done[0].error().message();
  EXPECT_EQ(done[1].state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(done[2].state(), v1::JOB_STATE_SUCCEEDED) << done[2].error().message();
  c.kill_worker(0);
  const std::string a_queued = submit(subject.scan, c.client_token());
  const int64_t blobs_before = c.blob_count();

  const CliResult by_client = c.cli({"erase-tenant", "tenant-a"});
  EXPECT_EQ(by_client.exit_code, 1) << by_client.out;
  EXPECT_NE(by_client.err.find("PERMISSION_DENIED"), std::string::npos) << by_client.err;

  const CliResult erased = c.cli({"erase-tenant", "tenant-a"}, c.operator_token());
  ASSERT_EQ(erased.exit_code, 0) << erased.err;
  EXPECT_NE(erased.out.find("of 2 finished job(s) deleted"), std::string::npos) << erased.out;
  EXPECT_NE(erased.out.find("1 job(s) not finished"), std::string::npos) << erased.out;
  EXPECT_LT(c.blob_count(), blobs_before) << "the failed job's scan, which nothing else keeps";
  const CliResult again = c.cli({"erase-tenant", "tenant-a"}, c.operator_token());
  EXPECT_NE(again.out.find("of 0 finished job(s) deleted"), std::string::npos) << again.out;

  const CliResult a_fetch = c.cli({"fetch", a_done, "--out", c.dir() + "/a"});
  EXPECT_EQ(a_fetch.exit_code, 1);
  EXPECT_NE(a_fetch.err.find("were deleted"), std::string::npos) << a_fetch.err;
  const CliResult b_fetch =
      c.cli({"fetch", b_done, "--out", c.dir() + "/b"}, c.other_tenant_token());
  EXPECT_EQ(b_fetch.exit_code, 0) << "the other tenant's artifacts stay: " << b_fetch.err;

  c.start_worker(1);
  const std::vector<v1::Job> later = c.wait_terminal({a_queued}, 120);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later[0].state(), v1::JOB_STATE_SUCCEEDED)
      << "the job left queued keeps its scan: " << later[0].error().message();
}

}  // namespace
}  // namespace scanrig::testing
