// The /metrics endpoints of a real front end and a real worker, scraped over HTTP while and
// after a job runs through them: every figure the endpoint promises is checked against what
// the test made happen.
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <sstream>
#include <thread>

#include "integration/service_cluster.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

// GET http://address/path; the body, or "" with a test failure.
std::string scrape(const std::string& address, const std::string& path = "/metrics",
                   int* status = nullptr) {
  const size_t colon = address.rfind(':');
  httplib::Client http(address.substr(0, colon), std::stoi(address.substr(colon + 1)));
  http.set_connection_timeout(5);
  http.set_read_timeout(5);
  auto response = http.Get(path.c_str());
  if (!response) {
    ADD_FAILURE() << "GET http://" << address << path << " failed";
    return "";
  }
  if (status != nullptr) *status = response->status;
  return response->body;
}

// The value of the sample `series` (name with its labels, exactly as rendered); -1 if absent.
double sample(const std::string& text, const std::string& series) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.size() > series.size() && line.compare(0, series.size(), series) == 0 &&
        line[series.size()] == ' ') {
      return std::stod(line.substr(series.size() + 1));
    }
  }
  return -1;
}

std::string wait_for_file(const std::string& path) {
  for (int i = 0; i < 500 && !fs::exists(path); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return first_line(slurp(path));
}

TEST(ServiceMetrics, FrontEndAndWorkerEndpointsCountAJobThroughBoth) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";  // the real lease, upload and complete code, a short pipeline
  o.metrics_listen = "127.0.0.1:0";
  Cluster c(o);
  c.start_server();
  const std::string fe = wait_for_file(c.dir() + "/data/metrics.addr");
  ASSERT_FALSE(fe.empty()) << "the front end wrote no metrics.addr";
  int status = 0;
  scrape(fe, "/nothing", &status);
  EXPECT_EQ(status, 404) << "only /metrics is served";

  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string before = scrape(fe);
  EXPECT_EQ(sample(before, R"(scanrig_jobs{state="QUEUED"})"), 1) << before;
  EXPECT_EQ(sample(before, "scanrig_queue_depth"), 1) << "one job waits for a worker";
  EXPECT_EQ(sample(before, "scanrig_jobs_submitted_total"), 1);
  EXPECT_EQ(sample(before, R"(scanrig_upload_bytes_total{kind="scan"})"),
            static_cast<double>(fs::file_size(subject.scan)))
      << "every byte of the scan is counted once";

  c.start_worker(0, {"--metrics-listen", "127.0.0.1:0"});
  const std::string wk = wait_for_file(c.dir() + "/work0/metrics.addr");
  ASSERT_FALSE(wk.empty()) << "the worker wrote no metrics.addr";
  const std::string id = first_line(r.out);
  const auto jobs = c.wait_terminal({id}, 120);
  ASSERT_EQ(jobs[0].state(), v1::JOB_STATE_SUCCEEDED) << jobs[0].error().message();

  const std::string after = scrape(fe);
  EXPECT_EQ(sample(after, R"(scanrig_jobs{state="SUCCEEDED"})"), 1) << after;
  EXPECT_EQ(sample(after, R"(scanrig_jobs{state="QUEUED"})"), 0) << "a state's series stays at 0";
  EXPECT_EQ(sample(after, "scanrig_queue_depth"), 0);
  EXPECT_EQ(sample(after, "scanrig_job_store_up"), 1);
  EXPECT_EQ(sample(after, "scanrig_attempts_started_total"), 1);
  EXPECT_EQ(sample(after, R"(scanrig_attempts_ended_total{outcome="succeeded"})"), 1);
  EXPECT_EQ(sample(after, R"(scanrig_attempts_ended_total{outcome="retried"})"), 0);
  EXPECT_EQ(sample(after, "scanrig_lease_expiries_total"), 0) << "no lease expired";
  EXPECT_GT(sample(after, R"(scanrig_upload_bytes_total{kind="artifact"})"), 0)
      << "the worker uploaded report.json at least";
  const std::string complete = R"({method="/scanrig.v1.WorkerService/Complete")";
  EXPECT_EQ(sample(after, "scanrig_rpc_duration_seconds_count" + complete + "}"), 1)
      << "one Complete, timed";
  EXPECT_EQ(sample(after, "scanrig_rpc_duration_seconds_bucket" + complete + R"(,le="+Inf"})"), 1);
  EXPECT_EQ(sample(after, "scanrig_rpc_total" + complete + R"(,code="OK"})"), 1);
  EXPECT_GE(
      sample(after, R"(scanrig_rpc_total{method="/scanrig.v1.JobService/SubmitJob",code="OK"})"),
      1);
  EXPECT_EQ(sample(after, R"(scanrig_stage_duration_seconds_count{stage="decode"})"), 1)
      << "the worker's stage times reach the front end with Complete\n"
      << after;
  EXPECT_EQ(sample(after, R"(scanrig_stage_duration_seconds_count{stage="upload"})"), 1);

  // The worker counts the attempt once Complete has returned, which can be after the front end
  // shows the job SUCCEEDED: give it a moment (a slowed worker, as under ASan, is seen later).
  std::string w = scrape(wk);
  for (int i = 0; i < 50 && sample(w, R"(scanrig_worker_attempts_total{outcome="succeeded"})") < 1;
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    w = scrape(wk);
  }
  EXPECT_EQ(sample(w, R"(scanrig_worker_attempts_total{outcome="succeeded"})"), 1) << w;
  EXPECT_EQ(sample(w, R"(scanrig_worker_attempts_total{outcome="failed"})"), 0);
  EXPECT_EQ(sample(w, "scanrig_worker_attempt_duration_seconds_count"), 1);
  EXPECT_EQ(sample(w, R"(scanrig_worker_stage_duration_seconds_count{stage="decode"})"), 1);
  EXPECT_EQ(sample(w, "scanrig_worker_fetched_bytes_total"),
            static_cast<double>(fs::file_size(subject.scan)));
  EXPECT_EQ(sample(w, "scanrig_worker_uploaded_bytes_total"),
            sample(after, R"(scanrig_upload_bytes_total{kind="artifact"})"))
      << "what the worker sent is what the front end received";
  EXPECT_EQ(sample(w, "scanrig_worker_busy"), 0) << "idle after the job";
}

}  // namespace
}  // namespace scanrig::testing
