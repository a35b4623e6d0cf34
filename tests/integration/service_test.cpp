// The service end to end with real processes on 127.0.0.1 (acceptance): scanrig-server,
// scanrig-worker running the real `scanrig run`, and the scanrig CLI.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "core/file_io.h"
#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using service::JobState;

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

std::vector<v1::Job> list_all(const Cluster& c, v1::JobState state = v1::JOB_STATE_UNSPECIFIED) {
  auto stub = c.job_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, c.operator_token());
  v1::ListJobsRequest req;
  req.set_state(state);
  req.set_page_size(1000);
  v1::ListJobsResponse resp;
  EXPECT_TRUE(stub->ListJobs(&ctx, req, &resp).ok()) << "ListJobs as operator";
  return {resp.jobs().begin(), resp.jobs().end()};
}

int succeeded_transitions(service::SqliteJobStore& store, const std::string& id) {
  auto log = store.transitions(service::JobId(id));
  EXPECT_TRUE(log.ok());
  int n = 0;
  for (const auto& t : *log) n += t.to == JobState::kSucceeded ? 1 : 0;
  return n;
}

std::string wait_running(const Cluster& c, const std::string& id, int timeout_s = 60) {
  for (int i = 0; i < timeout_s * 20; ++i) {
    if (c.get_job(id).state() == v1::JOB_STATE_RUNNING) return id;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return "";
}

TEST(ServiceIntegration, ThreeJobsFromTheCliWithTwoWorkers) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  c.start_worker(0);
  c.start_worker(1);
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
    ASSERT_EQ(r.exit_code, 0) << "submit failed: " << r.err;
    ids.push_back(first_line(r.out));
  }
  for (const auto& id : ids) {
    const CliResult w = c.cli({"watch", id});
    EXPECT_EQ(w.exit_code, 0) << "watch of " << id << " did not end SUCCEEDED: " << w.out << w.err;
  }
  for (const auto& id : ids) {
    const v1::Job job = c.get_job(id);
    ASSERT_EQ(job.state(), v1::JOB_STATE_SUCCEEDED)
        << id << " ended " << v1::JobState_Name(job.state()) << ": " << job.error().message();
    const std::string out = c.dir() + "/fetched-" + id;
    const CliResult f = c.cli({"fetch", id, "--out", out});
    ASSERT_EQ(f.exit_code, 0) << "fetch failed: " << f.err;
    ASSERT_GT(job.artifacts_size(), 0) << "a succeeded job has artifacts";
    bool has_report = false;
    for (const auto& a : job.artifacts()) {
      const fs::path p = fs::path(out) / a.name();
      ASSERT_TRUE(fs::exists(p)) << "artifact " << a.name() << " was downloaded";
      auto digest = service::sha256_of_file(p.string());
      ASSERT_TRUE(digest.ok());
      EXPECT_EQ(digest->value(), a.sha256()) << "downloaded " << a.name() << " matches its digest";
      if (a.name() == "report.json") {
        has_report = true;
        std::ifstream in(p);
        const auto report = nlohmann::json::parse(in, nullptr, false);
        EXPECT_TRUE(report.is_object()) << "report.json is a JSON object";
      }
    }
    EXPECT_TRUE(has_report) << "every job delivers report.json";
    EXPECT_GT(job.levels_size(), 0) << "the job carries its per-level report";
    for (const auto& level : job.levels()) {
      EXPECT_TRUE(level.metrics().contains("coverage_5mm"))
          << level.name() << ": the API carries the coverage of every level";
      EXPECT_TRUE(level.metrics().contains("backward.mean_m"))
          << level.name() << ": the API carries scan -> reconstruction";
    }
  }
  EXPECT_EQ(c.stop_server(SIGTERM), 0) << "SIGTERM drains and exits 0";
  auto store = c.open_store();
  for (const auto& id : ids) EXPECT_EQ(succeeded_transitions(*store, id), 1) << id;
}

TEST(ServiceIntegration, WorkerKilledMidJobTenTimesEveryJobSucceedsOnce) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.max_attempts = 20;  // ten kills may all hit one job
  o.lease_ttl_ms = 2000;
  o.pipeline_until = "decode";  // short jobs: the kills, leases and completions are the point
  Cluster c(o);
  c.start_server();
  c.start_worker(0);
  c.start_worker(1);
  std::vector<std::string> ids;
  const auto submit = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
      ASSERT_EQ(r.exit_code, 0) << r.err;
      ids.push_back(first_line(r.out));
    }
  };
  submit(20);
  std::mt19937 rng(42);
  int kills = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(150);
  while (kills < 10 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300 + rng() % 700));
    // A short job finishes within about one CLI submit, so the workers drain the queue as fast
    // as it is filled: top it up whenever it is empty, running or not, so that the next poll
    // finds a job running for a kill to land on.
    if (list_all(c, v1::JOB_STATE_QUEUED).empty() && ids.size() < 80) submit(4);
    if (list_all(c, v1::JOB_STATE_RUNNING).empty()) continue;
    const int victim = static_cast<int>(rng() % 2);
    c.kill_worker(victim);
    ++kills;
    std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 500));
    c.start_worker(victim);
  }
  EXPECT_EQ(kills, 10) << "ten kills landed while a job was running";
  const auto jobs = c.wait_terminal(ids, 240);
  int retried = 0;
  for (const auto& j : jobs) {
    EXPECT_EQ(j.state(), v1::JOB_STATE_SUCCEEDED)
        << j.job_id() << " ended " << v1::JobState_Name(j.state()) << ": " << j.error().message();
    retried += j.attempt() > 1 ? 1 : 0;
  }
  EXPECT_GT(retried, 0) << "some job was re-leased after its worker died";
  c.stop_server();
  auto store = c.open_store();
  for (const auto& id : ids) {
    EXPECT_EQ(succeeded_transitions(*store, id), 1) << id << " was completed exactly once";
  }
  EXPECT_TRUE(store->check_integrity().ok()) << "integrity_check";
}

TEST(ServiceIntegration, FrontEndKilledBetweenSubmitsLosesAndDoublesNothing) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  std::map<std::string, std::string> acked;  // idempotency key -> job id
  for (int i = 0; i < 24; ++i) {
    const std::string key = "key-" + std::to_string(i);
    // The CLI retries UNAVAILABLE with the same key; a submit the kill interrupted is retried
    // by the test until acknowledged, as a booth would.
    CliResult r;
    for (int attempt = 0; attempt < 20; ++attempt) {
      r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--idempotency-key", key,
                 "--timeout", "5"});
      if (r.exit_code == 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ASSERT_EQ(r.exit_code, 0) << "submit " << key << " never acknowledged: " << r.err;
    acked[key] = first_line(r.out);
    if (i % 6 == 5) {
      c.stop_server(SIGKILL);
      c.start_server();
    }
  }
  c.stop_server(SIGKILL);
  c.start_server();
  const auto jobs = list_all(c);
  std::map<std::string, int> per_key;
  for (const auto& j : jobs) per_key[j.idempotency_key()]++;
  for (const auto& [key, id] : acked) {
    EXPECT_EQ(per_key[key], 1) << "acknowledged " << key << " exists exactly once";
    EXPECT_EQ(c.get_job(id).job_id(), id) << "acknowledged job " << id << " survived the kills";
  }
  EXPECT_EQ(jobs.size(), acked.size()) << "no job exists that was not acknowledged once";
  c.stop_server();
  EXPECT_TRUE(c.open_store()->check_integrity().ok()) << "integrity_check after kills";
}

TEST(ServiceIntegration, PausedWorkerCannotCompleteAfterAnotherDid) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.lease_ttl_ms = 1500;
  Cluster c(o);
  c.start_server();
  c.start_worker(0);
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string id = first_line(r.out);
  ASSERT_EQ(wait_running(c, id), id) << "worker 0 leased the job";
  c.signal_worker(0, SIGSTOP);
  // Past the lease: the sweeper re-queues the job; worker 1 runs attempt 2 to the end.
  c.start_worker(1);
  const auto done = c.wait_terminal({id}, 120);
  ASSERT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED) << done[0].error().message();
  // Usually attempt 2; on a loaded machine worker 1 can miss its own short lease once more.
  EXPECT_GE(done[0].attempt(), 2) << "a later attempt than the paused worker's completed";
  c.signal_worker(0, SIGCONT);
  std::this_thread::sleep_for(std::chrono::seconds(3));  // worker 0 wakes and tries its calls
  EXPECT_TRUE(c.worker_alive(0)) << "the stale worker keeps serving";
  const v1::Job after = c.get_job(id);
  EXPECT_EQ(after.state(), v1::JOB_STATE_SUCCEEDED) << "the result stays";
  EXPECT_EQ(after.attempt(), done[0].attempt()) << "the stale worker changed nothing";
  c.stop_server();
  auto store = c.open_store();
  EXPECT_EQ(succeeded_transitions(*store, id), 1) << "one accepted completion";
  auto stale = store->attempt_artifacts(service::JobId(id), 1);
  ASSERT_TRUE(stale.ok());
  EXPECT_TRUE(stale->empty()) << "no upload of the stale attempt was accepted";
}

TEST(ServiceIntegration, StaleTokenIsRejectedOnEveryWorkerCall) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.lease_ttl_ms = 1000;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string id = first_line(r.out);
  auto stub = c.worker_stub();
  v1::LeaseResponse lease;
  {
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::LeaseRequest req;
    req.set_worker_id("test-stale");
    req.set_wait_ms(3000);
    ASSERT_TRUE(stub->Lease(&ctx, req, &lease).ok());
    ASSERT_EQ(lease.job_id(), id) << "the test leased the job itself";
  }
  c.start_worker(0);  // takes attempt 2 once the test's lease expires, and completes it
  const auto done = c.wait_terminal({id}, 120);
  ASSERT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED) << done[0].error().message();
  {
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::HeartbeatRequest hb;
    hb.set_job_id(id);
    hb.set_lease_token(lease.lease_token());
    v1::HeartbeatResponse resp;
    EXPECT_EQ(stub->Heartbeat(&ctx, hb, &resp).error_code(), grpc::StatusCode::FAILED_PRECONDITION)
        << "stale heartbeat";
  }
  {
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::CompleteRequest req;
    req.set_job_id(id);
    req.set_lease_token(lease.lease_token());
    v1::CompleteResponse resp;
    EXPECT_EQ(stub->Complete(&ctx, req, &resp).error_code(), grpc::StatusCode::FAILED_PRECONDITION)
        << "stale complete";
  }
  {
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::FailRequest req;
    req.set_job_id(id);
    req.set_lease_token(lease.lease_token());
    v1::FailResponse resp;
    EXPECT_EQ(stub->Fail(&ctx, req, &resp).error_code(), grpc::StatusCode::FAILED_PRECONDITION)
        << "stale fail";
  }
  {
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::UploadArtifactResponse resp;
    auto writer = stub->UploadArtifact(&ctx, &resp);
    v1::UploadArtifactRequest msg;
    msg.mutable_header()->set_job_id(id);
    msg.mutable_header()->set_lease_token(lease.lease_token());
    msg.mutable_header()->mutable_artifact()->set_name("x.txt");
    msg.mutable_header()->mutable_artifact()->set_size(1);
    msg.mutable_header()->mutable_artifact()->set_sha256(service::sha256_of("x").value());
    writer->Write(msg);
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(), grpc::StatusCode::FAILED_PRECONDITION)
        << "stale upload";
  }
  EXPECT_EQ(c.get_job(id).state(), v1::JOB_STATE_SUCCEEDED) << "the result stands";
}

TEST(ServiceIntegration, CancelQueuedAndRunningJobs) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  const CliResult q = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(q.exit_code, 0) << q.err;
  const std::string queued = first_line(q.out);
  const CliResult cq = c.cli({"cancel", queued});
  EXPECT_EQ(cq.exit_code, 0) << cq.err;
  c.start_worker(0);
  const CliResult rr = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(rr.exit_code, 0) << rr.err;
  const std::string running = first_line(rr.out);
  ASSERT_EQ(wait_running(c, running), running) << "the second job started";
  const CliResult cr = c.cli({"cancel", running});
  EXPECT_EQ(cr.exit_code, 0) << cr.err;
  const CliResult w = c.cli({"watch", running});
  EXPECT_EQ(w.exit_code, 4) << "watch of a cancelled job exits 4: " << w.out << w.err;
  const v1::Job jq = c.get_job(queued);
  EXPECT_EQ(jq.state(), v1::JOB_STATE_CANCELLED) << "queued job cancelled";
  EXPECT_EQ(jq.attempt(), 0) << "a job cancelled while queued is never leased";
  EXPECT_EQ(c.get_job(running).state(), v1::JOB_STATE_CANCELLED) << "running job cancelled";
  // The worker dropped the cancelled job and serves the next one.
  const CliResult n = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(n.exit_code, 0) << n.err;
  const std::string next = first_line(n.out);
  EXPECT_EQ(wait_running(c, next), next) << "the worker serves on after a cancel";
  EXPECT_TRUE(c.worker_alive(0)) << "the worker survived the cancel";
  ASSERT_EQ(c.cli({"cancel", next}).exit_code, 0);
  const CliResult again = c.cli({"cancel", running});
  EXPECT_EQ(again.exit_code, 0) << "cancelling a cancelled job again is a no-op";
  EXPECT_NE(again.out.find("already"), std::string::npos) << again.out;
  EXPECT_EQ(c.get_job(running).state(), v1::JOB_STATE_CANCELLED) << "cancel is final";
}

TEST(ServiceIntegration, IdempotentSubmit) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  const CliResult a = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks,
                             "--idempotency-key", "booth-7-capture-1"});
  const CliResult b = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks,
                             "--idempotency-key", "booth-7-capture-1"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(first_line(a.out), first_line(b.out)) << "the same key returns the same job";
  const std::string other = c.dir() + "/other_landmarks.json";
  {
    std::ifstream in(subject.landmarks);
    auto j = nlohmann::json::parse(in);
    j["units"] = "m";
    std::ofstream(other) << j.dump(1);
  }
  const CliResult d = c.cli(
      {"submit", subject.scan, "--landmarks", other, "--idempotency-key", "booth-7-capture-1"});
  EXPECT_EQ(d.exit_code, 1) << "the same key with another payload fails";
  EXPECT_NE(d.err.find("ALREADY_EXISTS"), std::string::npos) << d.err;
  EXPECT_EQ(list_all(c).size(), 1u) << "one job exists";
}

TEST(ServiceIntegration, AuthenticationAndTenantIsolation) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  const CliResult mine = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(mine.exit_code, 0) << mine.err;
  const std::string id = first_line(mine.out);
  auto stub = c.job_stub();
  auto status_with = [&](const std::string& token, const std::string& job) {
    grpc::ClientContext ctx;
    prepare_call(ctx, token);
    v1::GetJobRequest req;
    req.set_job_id(job);
    v1::Job out;
    return stub->GetJob(&ctx, req, &out);
  };
  EXPECT_EQ(status_with("", id).error_code(), grpc::StatusCode::UNAUTHENTICATED) << "no token";
  EXPECT_EQ(status_with("not-a-valid-token-xyz", id).error_code(),
            grpc::StatusCode::UNAUTHENTICATED)
      << "wrong token";
  const CliResult cli_wrong = c.cli({"status", id}, "wrong-token-0000000");
  EXPECT_EQ(cli_wrong.exit_code, 1) << "the CLI fails on a wrong token";
  EXPECT_NE(cli_wrong.err.find("UNAUTHENTICATED"), std::string::npos) << cli_wrong.err;
  const grpc::Status other = status_with(c.other_tenant_token(), id);
  const grpc::Status missing = status_with(c.other_tenant_token(), "j-000000000000000000000000");
  EXPECT_EQ(other.error_code(), grpc::StatusCode::NOT_FOUND) << "another tenant's job";
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::NOT_FOUND) << "a missing job";
  EXPECT_EQ(other.error_message().find(id) != std::string::npos,
            missing.error_message().find("j-000000000000000000000000") != std::string::npos)
      << "the two answers have the same form";
  const CliResult cancel_other = c.cli({"cancel", id}, c.other_tenant_token());
  EXPECT_EQ(cancel_other.exit_code, 1) << "another tenant cannot cancel";
  EXPECT_NE(cancel_other.err.find("NOT_FOUND"), std::string::npos) << cancel_other.err;
  const CliResult list_other = c.cli({"list"}, c.other_tenant_token());
  EXPECT_EQ(list_other.out.find(id), std::string::npos) << "list shows only own jobs";
  EXPECT_EQ(status_with(c.worker_token(), id).error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << "a worker token cannot read jobs";
  auto wstub = c.worker_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, c.client_token());
  v1::LeaseRequest lreq;
  v1::LeaseResponse lresp;
  EXPECT_EQ(wstub->Lease(&ctx, lreq, &lresp).error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << "a client token cannot lease";
}

TEST(ServiceIntegration, OversizeUploadIsRefusedWithNothingStored) {
  ClusterOptions o;
  o.max_scan_bytes = 1 << 20;
  Cluster c(o);
  c.start_server();
  const std::string big = c.dir() + "/big.drc";
  {
    std::string bytes = "DRACO";
    bytes.resize(3 << 20, 'x');
    std::ofstream(big, std::ios::binary) << bytes;
  }
  const CliResult r = c.cli({"submit", big, "--landmarks", small_subject().landmarks});
  EXPECT_EQ(r.exit_code, 1) << "oversize submit fails";
  EXPECT_NE(r.err.find("RESOURCE_EXHAUSTED"), std::string::npos) << r.err;
  EXPECT_EQ(c.blob_count(), 0) << "no blob was stored";
  EXPECT_EQ(c.temp_blob_count(), 0) << "no temporary file was left";
  EXPECT_TRUE(list_all(c).empty()) << "no job was created";
}

TEST(ServiceIntegration, CorruptDracoFailsTheJobAndTheWorkerServesOn) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  const pid_t worker = c.start_worker(0);
  // A real scan with its body overwritten: the header survives the pre-check, the decoder
  // (in the child) rejects the rest.
  const std::string corrupt = c.dir() + "/corrupt.drc";
  {
    std::string bytes = read_file(subject.scan).value_or("");
    ASSERT_GT(bytes.size(), 16u);
    std::mt19937 rng(7);
    for (size_t i = 16; i < bytes.size(); ++i) bytes[i] = static_cast<char>(rng());
    std::ofstream(corrupt, std::ios::binary) << bytes;
  }
  const CliResult bad = c.cli({"submit", corrupt, "--landmarks", subject.landmarks, "--wait"});
  EXPECT_EQ(bad.exit_code, 1) << "a corrupt scan's job fails: " << bad.out << bad.err;
  const CliResult junk_header =
      c.cli({"submit", c.dir() + "/config.json", "--landmarks", subject.landmarks});
  EXPECT_EQ(junk_header.exit_code, 1) << "only .drc is accepted";
  const auto jobs = list_all(c);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].state(), v1::JOB_STATE_FAILED) << "corrupt Draco -> FAILED";
  EXPECT_EQ(jobs[0].error().code(), "INVALID_ARGUMENT") << jobs[0].error().message();
  EXPECT_EQ(jobs[0].attempt(), 1) << "bad input is not retried";
  const CliResult good =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--wait"});
  EXPECT_EQ(good.exit_code, 0) << "the worker serves on: " << good.err;
  EXPECT_TRUE(c.worker_alive(0)) << "the worker process survived";
  EXPECT_EQ(c.worker_pid(0), worker) << "same worker process";
}

}  // namespace
}  // namespace scanrig::testing
