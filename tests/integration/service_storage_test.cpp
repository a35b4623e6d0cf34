// The front end's storage with real processes: quotas refuse an upload before it is stored,
// a full disk (the front end's RLIMIT_FSIZE) leaves no partial blob and no job, and the
// retention sweep and blob collector run beside live jobs without taking what they need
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
  EXPECT_NE(f.err.find("deleted by the retention policy"), std::string::npos) << f.err;
  EXPECT_EQ(c.stop_server(SIGTERM), 0);
  const std::string log = slurp(c.dir() + "/server.out") + slurp(c.dir() + "/server.log");
  EXPECT_NE(log.find("storage sweep:"), std::string::npos) << "the sweep reports what it did";
}

}  // namespace
}  // namespace scanrig::testing
