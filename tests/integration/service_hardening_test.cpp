// The service under abuse, with real processes on 127.0.0.1: many long-lived streams from one
// tenant, idle uploads, a front end killed under its supervised workers, and what a failure
// message may tell a client.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"
#include "proto/rpc_util.h"

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;
namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

int thread_count(pid_t pid) {
  std::istringstream status(slurp("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
  }
  return -1;
}

bool process_gone(pid_t pid) { return !Cluster::process_alive(pid); }

// Polls until `parent` has at least `count` live children, or about 10 s pass.
std::vector<pid_t> wait_for_children(pid_t parent, size_t count) {
  std::vector<pid_t> kids = Cluster::children_of(parent);
  for (int i = 0; i < 1000 && kids.size() < count; ++i) {
    std::this_thread::sleep_for(milliseconds(10));
    kids = Cluster::children_of(parent);
  }
  return kids;
}

// `scanrig submit` prints the job id on its first line.
std::string submit_id(const CliResult& r) { return r.out.substr(0, r.out.find('\n')); }

struct Watcher {
  std::unique_ptr<grpc::ClientContext> ctx = std::make_unique<grpc::ClientContext>();
  std::unique_ptr<grpc::ClientReader<v1::Job>> reader;
};

Watcher open_watch(v1::JobService::Stub& stub, const std::string& token, const std::string& id) {
  Watcher w;
  w.ctx->AddMetadata("authorization", "Bearer " + token);
  w.ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  v1::WatchJobRequest req;
  req.set_job_id(id);
  w.reader = stub.WatchJob(w.ctx.get(), req);
  return w;
}

// 300 open WatchJob streams of one tenant (over several connections, as many clients would
// open them) hold no front-end thread each: another tenant's submit and the workers' lease,
// heartbeat and complete go through, and every watcher sees its job finish.
TEST(ServiceHardening, ThreeHundredWatchStreamsStarveNoOneElse) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  o.max_watch_streams_per_tenant = 400;
  Cluster c(o);
  c.start_server();
  const CliResult first = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::string watched = submit_id(first);
  ASSERT_FALSE(watched.empty()) << first.out;

  constexpr int kStreams = 300, kChannels = 6;
  std::vector<std::unique_ptr<v1::JobService::Stub>> stubs;
  for (int i = 0; i < kChannels; ++i) {
    grpc::ChannelArguments args;
    args.SetInt("scanrig.channel", i);  // distinct arguments: a connection of its own
    stubs.push_back(v1::JobService::NewStub(
        grpc::CreateCustomChannel(c.address(), grpc::InsecureChannelCredentials(), args)));
  }
  std::vector<Watcher> watchers;
  for (int i = 0; i < kStreams; ++i) {
    watchers.push_back(open_watch(*stubs[i % kChannels], c.client_token(), watched));
  }
  for (int i = 0; i < kStreams; ++i) {
    v1::Job job;
    ASSERT_TRUE(watchers[i].reader->Read(&job)) << "watch " << i << " opened";
    EXPECT_EQ(job.state(), v1::JOB_STATE_QUEUED);
  }
  const int threads = thread_count(c.server_pid());
  EXPECT_LT(threads, 120) << "300 open watches must not hold a front-end thread each";

  // Another tenant submits, a worker leases, heartbeats and completes both jobs.
  c.start_worker(0);
  const auto t0 = steady_clock::now();
  const CliResult other = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks,
                                 "--idempotency-key", "tenant-b-1", "--wait"},
                                c.other_tenant_token());
  EXPECT_EQ(other.exit_code, 0) << "tenant B's job while tenant A holds 300 streams: " << other.out
                                << other.err;
  EXPECT_LT(steady_clock::now() - t0, std::chrono::seconds(60));
  const auto done = c.wait_terminal({watched}, 60);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED);
  int finished = 0;
  for (auto& w : watchers) {
    v1::Job job, last;
    while (w.reader->Read(&job)) last = job;
    const grpc::Status st = w.reader->Finish();
    finished += st.ok() && last.state() == v1::JOB_STATE_SUCCEEDED ? 1 : 0;
  }
  EXPECT_EQ(finished, kStreams) << "every watcher saw SUCCEEDED and a clean end";
  EXPECT_EQ(slurp(c.dir() + "/server.log").find("Threadpool Exhausted"), std::string::npos);
}

TEST(ServiceHardening, WatchStreamsAreCappedPerTenant) {
  ClusterOptions o;
  o.max_watch_streams_per_tenant = 3;
  Cluster c(o);
  c.start_server();
  const Subject& subject = small_subject();
  const CliResult a = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  const CliResult b =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks}, c.other_tenant_token());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  auto stub = c.job_stub();
  std::vector<Watcher> open;
  for (int i = 0; i < 3; ++i) {
    open.push_back(open_watch(*stub, c.client_token(), submit_id(a)));
    v1::Job job;
    ASSERT_TRUE(open.back().reader->Read(&job)) << "watch " << i << " under the cap";
  }
  Watcher over = open_watch(*stub, c.client_token(), submit_id(a));
  v1::Job job;
  EXPECT_FALSE(over.reader->Read(&job));
  const grpc::Status refused = over.reader->Finish();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << refused.error_message();
  EXPECT_NE(refused.error_message().find("watch streams"), std::string::npos)
      << refused.error_message();
  Watcher other = open_watch(*stub, c.other_tenant_token(), submit_id(b));
  EXPECT_TRUE(other.reader->Read(&job)) << "another tenant is not affected by A's cap";
  for (auto& w : open) w.ctx->TryCancel();
  other.ctx->TryCancel();
}

// An upload that stops sending is cut after upload_idle_timeout_ms with DEADLINE_EXCEEDED,
// nothing of it is stored, and its upload slot is free again.
TEST(ServiceHardening, IdleUploadIsCutAndNothingIsStored) {
  ClusterOptions o;
  o.upload_idle_timeout_ms = 1000;
  Cluster c(o);
  c.start_server();
  const Subject& subject = small_subject();
  const std::string scan = slurp(subject.scan);
  auto stub = c.job_stub();
  // Four idle uploads: the tenant's whole allowance of concurrent uploads.
  struct Upload {
    grpc::ClientContext ctx;
    v1::SubmitJobResponse response;
    std::unique_ptr<grpc::ClientWriter<v1::SubmitJobRequest>> writer;
  };
  std::vector<std::unique_ptr<Upload>> uploads;
  const auto t0 = steady_clock::now();
  for (int i = 0; i < 4; ++i) {
    auto u = std::make_unique<Upload>();
    u->ctx.AddMetadata("authorization", "Bearer " + c.client_token());
    u->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    u->writer = stub->SubmitJob(&u->ctx, &u->response);
    v1::SubmitJobRequest msg;
    auto* h = msg.mutable_header();
    h->set_landmarks_json(slurp(subject.landmarks));
    h->set_scan_size(static_cast<int64_t>(scan.size()));
    h->set_scan_sha256(service::sha256_of(scan).value());
    ASSERT_TRUE(u->writer->Write(msg));
    msg.Clear();
    msg.set_chunk(scan.substr(0, 100));
    ASSERT_TRUE(u->writer->Write(msg));
    uploads.push_back(std::move(u));
  }
  std::this_thread::sleep_for(milliseconds(300));
  const CliResult blocked = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  EXPECT_EQ(blocked.exit_code, 1) << "a fifth concurrent upload is refused while four are open";
  EXPECT_NE(blocked.err.find("RESOURCE_EXHAUSTED"), std::string::npos) << blocked.err;

  for (auto& u : uploads) {
    const grpc::Status st = u->writer->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << st.error_message();
    EXPECT_NE(st.error_message().find("nothing was stored"), std::string::npos)
        << st.error_message();
  }
  const auto cut_after = steady_clock::now() - t0;
  EXPECT_GE(cut_after, milliseconds(900)) << "not cut before the idle limit";
  EXPECT_LT(cut_after, milliseconds(8000)) << "cut soon after the idle limit";
  EXPECT_EQ(c.temp_blob_count(), 0) << "no partial blob is left";
  EXPECT_EQ(c.blob_count(), 0) << "nothing of the idle uploads was stored";
  const CliResult again = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  EXPECT_EQ(again.exit_code, 0) << "the slots are free again: " << again.err;
}

// Workers started by a front end die with it when it is SIGKILLed, so a front end restarted
// on the same port runs exactly its own workers, each in a work folder of its own.
TEST(ServiceHardening, SupervisedWorkersDieWithTheirFrontEnd) {
  ClusterOptions o;
  o.embedded_workers = 2;
  Cluster c(o);
  c.start_server();
  const std::vector<pid_t> first = wait_for_children(c.server_pid(), 2);
  ASSERT_EQ(first.size(), 2u) << slurp(c.dir() + "/server.log");
  c.stop_server(SIGKILL);
  for (pid_t pid : first) {
    bool gone = false;
    for (int i = 0; i < 200 && !gone; ++i) {
      gone = process_gone(pid);
      if (!gone) std::this_thread::sleep_for(milliseconds(50));
    }
    EXPECT_TRUE(gone) << "worker " << pid << " outlived its SIGKILLed front end";
    if (!gone) kill(pid, SIGKILL);
  }
  c.start_server();  // same port, same data folder
  const std::vector<pid_t> second = wait_for_children(c.server_pid(), 2);
  EXPECT_EQ(second.size(), 2u) << "the restarted front end runs its own two workers";
  const Subject& subject = small_subject();
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--wait"});
  EXPECT_EQ(r.exit_code, 0) << "a job runs on the restarted service: " << r.out << r.err;
  c.stop_server(SIGTERM);
}

// A work folder is never shared: a second worker on a folder in use refuses to start.
TEST(ServiceHardening, WorkFolderInUseIsRefused) {
  Cluster c;
  c.start_server();
  c.start_worker(0);
  std::this_thread::sleep_for(milliseconds(500));
  ASSERT_TRUE(c.worker_alive(0));
  c.start_worker(1, {}, c.dir() + "/work0");
  bool exited = false;
  for (int i = 0; i < 100 && !exited; ++i) {
    exited = !c.worker_alive(1);
    if (!exited) std::this_thread::sleep_for(milliseconds(50));
  }
  EXPECT_TRUE(exited) << "a second worker on work0 must not run";
  EXPECT_NE(slurp(c.dir() + "/worker1.log").find("in use by another worker"), std::string::npos)
      << slurp(c.dir() + "/worker1.log");
  EXPECT_TRUE(c.worker_alive(0)) << "the first worker serves on";
}

// A failed job's message names the problem, not the worker's file layout.
TEST(ServiceHardening, FailureMessagesHaveNoInternalPaths) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  c.start_worker(0);
  std::string bytes = slurp(subject.scan);
  for (size_t i = bytes.size() / 3; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 7);
  const std::string corrupt = c.dir() + "/corrupt.drc";
  std::ofstream(corrupt, std::ios::binary) << bytes;
  const CliResult r = c.cli({"submit", corrupt, "--landmarks", subject.landmarks, "--wait"});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const v1::Job job = c.get_job(submit_id(r));
  ASSERT_EQ(job.state(), v1::JOB_STATE_FAILED);
  const std::string message = job.error().message();
  EXPECT_NE(message.find("scan.drc"), std::string::npos) << "names the input: " << message;
  EXPECT_EQ(message.find(c.dir()), std::string::npos) << "names a server path: " << message;
  EXPECT_EQ(message.find("/work"), std::string::npos) << message;
}

// A pipeline that stops reporting progress (SIGSTOPped here, as a hung one would be) is
// stopped after the worker's --max-silent-seconds, and the job is retried and succeeds.
TEST(ServiceHardening, StalledPipelineIsStoppedAndRetried) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "fit";
  Cluster c(o);
  c.start_server();
  const pid_t worker = c.start_worker(0, {"--max-silent-seconds", "2"});
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string id = submit_id(r);
  const std::vector<pid_t> kids = wait_for_children(worker, 1);
  const pid_t child = kids.empty() ? -1 : kids.front();
  ASSERT_GT(child, 0) << "the worker started a pipeline child";
  kill(child, SIGSTOP);
  const auto done = c.wait_terminal({id}, 120);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_EQ(done[0].state(), v1::JOB_STATE_SUCCEEDED) << done[0].error().message();
  EXPECT_EQ(done[0].attempt(), 2) << "the stalled attempt was ended and the job retried";
  EXPECT_TRUE(process_gone(child)) << "the stalled child was killed";
  EXPECT_NE(slurp(c.dir() + "/worker0.log").find("no progress"), std::string::npos);
}

// A settings typo is refused at submit, before the upload and the lease, with the message the
// local `scanrig run` gives for the same file; nothing is stored.
TEST(ServiceHardening, SettingsTypoIsRefusedAtSubmitAsScanrigRunRefusesIt) {
  const Subject& subject = small_subject();
  Cluster c;
  c.start_server();
  const std::string settings = c.dir() + "/typo.json";
  std::ofstream(settings) << R"({"fit": {"lamda": 0.5}})";
  const CliResult submit =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--settings", settings});
  EXPECT_EQ(submit.exit_code, 1) << submit.out << submit.err;
  EXPECT_NE(submit.err.find("INVALID_ARGUMENT"), std::string::npos) << submit.err;
  EXPECT_NE(submit.err.find("lamda"), std::string::npos) << "names the key: " << submit.err;
  EXPECT_EQ(c.blob_count(), 0) << "nothing was uploaded";
  const CliResult run = c.cli({"run", subject.scan, "--landmarks", subject.landmarks, "--settings",
                               settings, "--out", c.dir() + "/local"});
  EXPECT_EQ(run.exit_code, 1) << run.err;
  // "scanrig run: <message>"; the service's refusal carries the same message.
  const std::string prefix = "scanrig run: ";
  const size_t at = run.err.find(prefix);
  ASSERT_NE(at, std::string::npos) << run.err;
  const std::string message =
      run.err.substr(at + prefix.size(), run.err.find('\n', at) - at - prefix.size());
  EXPECT_NE(message.find("lamda"), std::string::npos) << message;
  EXPECT_NE(submit.err.find(message), std::string::npos)
      << "submit: " << submit.err << "\nrun: " << message;
  // A bad value (not a key) is refused the same way, for the metrics too.
  std::ofstream(settings, std::ios::trunc) << R"({"metrics": {"samples": -5}})";
  const CliResult bad_value =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--settings", settings});
  EXPECT_EQ(bad_value.exit_code, 1);
  EXPECT_NE(bad_value.err.find("samples"), std::string::npos) << bad_value.err;
}

// TLS end to end with certificates made by openssl: the CLI and a worker connect with
// --tls-ca, a plaintext client is refused, and with a client CA configured a worker must show
// a certificate it signed (mTLS) while clients still need only the server's CA.
TEST(ServiceHardening, TlsAndWorkerClientCertificates) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.mtls = true;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  const std::string ca = c.tls_dir() + "/ca.pem";
  const CliResult plain = c.cli({"list"});
  EXPECT_NE(plain.exit_code, 0) << "a plaintext client against a TLS front end: " << plain.out;
  const CliResult wrong_ca = c.cli({"list", "--tls-ca", c.tls_dir() + "/worker.pem"});
  EXPECT_NE(wrong_ca.exit_code, 0) << "a client that does not trust the server's CA";

  // A worker without a client certificate is not served; one with it runs the job.
  const CliResult submit =
      c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--tls-ca", ca});
  ASSERT_EQ(submit.exit_code, 0) << submit.err;
  const std::string id = submit.out.substr(0, submit.out.find('\n'));
  {
    auto stub = v1::WorkerService::NewStub(rpc::make_channel(c.worker_address(), ca));
    grpc::ClientContext ctx;
    prepare_call(ctx, c.worker_token());
    v1::LeaseRequest req;
    req.set_worker_id("no-certificate");
    v1::LeaseResponse lease;
    const grpc::Status st = stub->Lease(&ctx, req, &lease);
    EXPECT_FALSE(st.ok()) << "a worker without a client certificate leased " << lease.job_id();
    EXPECT_TRUE(lease.job_id().empty());
  }
  c.start_worker(1);
  const CliResult wait = c.cli({"watch", id, "--tls-ca", ca});
  EXPECT_EQ(wait.exit_code, 0) << wait.out << wait.err;
  EXPECT_EQ(c.get_job(id).state(), v1::JOB_STATE_SUCCEEDED);
}

// The workers a TLS front end starts itself connect with the CA the config names for them and,
// with a client CA configured, show their client certificate: no other worker runs here, so
// the job succeeds only if an embedded worker was served.
TEST(ServiceHardening, EmbeddedWorkersOfATlsFrontEndConnectWithTheirCertificates) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.mtls = true;
  o.embedded_workers = 1;
  o.pipeline_until = "decode";
  Cluster c(o);
  c.start_server();
  const CliResult r = c.cli({"submit", subject.scan, "--landmarks", subject.landmarks, "--wait",
                             "--tls-ca", c.tls_dir() + "/ca.pem"});
  EXPECT_EQ(r.exit_code, 0) << "a job on the embedded worker of a TLS front end: " << r.out << r.err
                            << slurp(c.dir() + "/server.log");
  c.stop_server(SIGTERM);
}

}  // namespace
}  // namespace scanrig::testing
