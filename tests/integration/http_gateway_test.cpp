// The HTTP/JSON gateway (docs/http_api.md) of a real scanrig-server on 127.0.0.1, with real
// workers where a job must finish: auth and tenant isolation, limits, resumable uploads over
// HTTP and gRPC, Server-Sent Events, Range downloads, and the OpenAPI document against the
// routes the server answers.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "integration/service_cluster.h"
#include "proto/contract/sha256.h"

namespace scanrig::testing {
namespace {

namespace v1 = scanrig::v1;
using nlohmann::json;

httplib::Headers bearer(const std::string& token) { return {{"Authorization", "Bearer " + token}}; }

// A front end with its HTTP gateway (and `workers` workers), and a client of the gateway.
struct Gateway {
  std::unique_ptr<Cluster> cluster;
  std::unique_ptr<httplib::Client> client;
};
Gateway start_gateway(ClusterOptions o, int workers = 0) {
  o.http = true;
  Gateway g;
  g.cluster = std::make_unique<Cluster>(o);
  g.cluster->start_server();
  for (int i = 0; i < workers; ++i) g.cluster->start_worker(i);
  g.client = std::make_unique<httplib::Client>("http://" + g.cluster->http_address());
  g.client->set_read_timeout(30, 0);
  return g;
}

json create_body(const std::string& scan, const std::string& landmarks_json) {
  return {{"landmarks_json", landmarks_json},
          {"scan_size", std::to_string(scan.size())},
          {"scan_sha256", service::sha256_of(scan).value()}};
}

// Creates an upload session for `scan`; its id ("" on failure, with a test failure).
std::string create_upload(httplib::Client& h, const std::string& token, const std::string& scan,
                          const std::string& landmarks) {
  auto r =
      h.Post("/v1/uploads", bearer(token), create_body(scan, landmarks).dump(), "application/json");
  EXPECT_TRUE(r && r->status == 201) << (r ? r->body : "no answer");
  if (!r || r->status != 201) return "";
  return json::parse(r->body)["upload"]["upload_id"];
}

httplib::Result patch(httplib::Client& h, const std::string& token, const std::string& id,
                      int64_t offset, const std::string& bytes) {
  httplib::Headers headers = bearer(token);
  headers.emplace("Upload-Offset", std::to_string(offset));
  return h.Patch("/v1/uploads/" + id, headers, bytes, "application/offset+octet-stream");
}

// Uploads `scan` in 3 PATCHes and finishes: the job's id.
std::string submit_over_http(httplib::Client& h, const std::string& token, const std::string& scan,
                             const std::string& landmarks) {
  const std::string id = create_upload(h, token, scan, landmarks);
  if (id.empty()) return "";
  const size_t step = scan.size() / 3 + 1;
  for (size_t at = 0; at < scan.size(); at += step) {
    auto r = patch(h, token, id, static_cast<int64_t>(at), scan.substr(at, step));
    EXPECT_TRUE(r && r->status == 200) << (r ? r->body : "no answer");
  }
  auto done = h.Post("/v1/uploads/" + id + "/finish", bearer(token), "", "application/json");
  EXPECT_TRUE(done && done->status == 201) << (done ? done->body : "no answer");
  if (!done || done->status != 201) return "";
  return json::parse(done->body)["job"]["job_id"];
}

std::string error_code(const httplib::Result& r) {
  if (!r) return "no answer";
  const json body = json::parse(r->body, nullptr, false);
  return body.is_object() && body.contains("error") ? body["error"].value("code", "") : "";
}

TEST(HttpGateway, AuthRolesAndTenantIsolationAsOverGrpc) {
  const Subject& subject = small_subject();
  Gateway g = start_gateway({});
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  const std::string scan = slurp(subject.scan), landmarks = slurp(subject.landmarks);
  const std::string job = submit_over_http(*h, c.client_token(), scan, landmarks);
  ASSERT_FALSE(job.empty());

  auto none = h->Get("/v1/jobs/" + job);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(error_code(none), "UNAUTHENTICATED");
  EXPECT_EQ(h->Get("/v1/jobs/" + job, bearer("not-a-token"))->status, 401);
  auto worker = h->Get("/v1/jobs/" + job, bearer(c.worker_token()));
  EXPECT_EQ(worker->status, 403);
  EXPECT_EQ(error_code(worker), "PERMISSION_DENIED");

  auto own = h->Get("/v1/jobs/" + job, bearer(c.client_token()));
  ASSERT_EQ(own->status, 200) << own->body;
  EXPECT_EQ(json::parse(own->body)["state"], "JOB_STATE_QUEUED");
  // The gRPC side sees the same job.
  EXPECT_EQ(c.get_job(job).state(), v1::JOB_STATE_QUEUED);

  // Another tenant's job is 404 exactly like a missing one (same code, same message shape).
  const std::string missing = "j-000000000000000000000000";
  auto other = h->Get("/v1/jobs/" + job, bearer(c.other_tenant_token()));
  auto absent = h->Get("/v1/jobs/" + missing, bearer(c.other_tenant_token()));
  ASSERT_EQ(other->status, 404);
  ASSERT_EQ(absent->status, 404);
  EXPECT_EQ(json::parse(other->body)["error"]["message"], "job " + job + " not found");
  EXPECT_EQ(json::parse(absent->body)["error"]["message"], "job " + missing + " not found");
  EXPECT_EQ(
      h->Post("/v1/jobs/" + job + "/cancel", bearer(c.other_tenant_token()), "", "application/json")
          ->status,
      404);
  EXPECT_EQ(h->Get("/v1/jobs/" + job + "/events", bearer(c.other_tenant_token()))->status, 404);
  auto listed = h->Get("/v1/jobs?state=QUEUED", bearer(c.other_tenant_token()));
  ASSERT_EQ(listed->status, 200);
  EXPECT_TRUE(json::parse(listed->body)["jobs"].empty());
  // Another tenant's upload session too.
  const std::string upload = create_upload(*h, c.client_token(), scan, landmarks);
  EXPECT_EQ(h->Get("/v1/uploads/" + upload, bearer(c.other_tenant_token()))->status, 404);
  EXPECT_EQ(patch(*h, c.other_tenant_token(), upload, 0, "x")->status, 404);

  auto mine = h->Get("/v1/jobs?state=QUEUED&page_size=10", bearer(c.client_token()));
  ASSERT_EQ(mine->status, 200);
  ASSERT_EQ(json::parse(mine->body)["jobs"].size(), 1u);
  EXPECT_EQ(h->Get("/v1/jobs?state=SLEEPING", bearer(c.client_token()))->status, 400);
  auto cancelled =
      h->Post("/v1/jobs/" + job + "/cancel", bearer(c.client_token()), "", "application/json");
  ASSERT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(json::parse(cancelled->body)["job"]["state"], "JOB_STATE_CANCELLED");
  // CORS from the config's allow-list.
  auto preflight = h->Options("/v1/uploads", {{"Origin", "https://portal.example"},
                                              {"Access-Control-Request-Method", "POST"}});
  EXPECT_EQ(preflight->status, 204);
  EXPECT_EQ(h->Options("/v1/uploads", {{"Origin", "https://elsewhere.example"}})->status, 403);
}

TEST(HttpGateway, OversizeUploadIsRefusedWithNothingStored) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.max_scan_bytes = 64 << 10;
  Gateway g = start_gateway(o);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  const std::string big(100 << 10, 'b');
  auto r = h->Post("/v1/uploads", bearer(c.client_token()),
                   create_body(big, slurp(subject.landmarks)).dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429) << r->body;
  EXPECT_EQ(error_code(r), "RESOURCE_EXHAUSTED");
  // A body past a session's declared size is refused before a byte of it is appended.
  const std::string small(1000, 's');
  const std::string id = create_upload(*h, c.client_token(), small, slurp(subject.landmarks));
  auto over = patch(*h, c.client_token(), id, 0, std::string(1001, 's'));
  ASSERT_TRUE(over);
  EXPECT_EQ(over->status, 429) << over->body;
  auto info = h->Get("/v1/uploads/" + id, bearer(c.client_token()));
  EXPECT_EQ(json::parse(info->body)["committed_bytes"], "0");
  EXPECT_EQ(h->Delete("/v1/uploads/" + id, bearer(c.client_token()))->status, 204);
  EXPECT_EQ(c.blob_count(), 0);
  EXPECT_EQ(c.temp_blob_count(), 0);
}

// Sends a PATCH that declares the whole rest of the scan but only `sent` bytes of it, then
// drops the connection, as a flaky link does.
void patch_and_drop(const Cluster& c, const std::string& id, int64_t offset,
                    const std::string& declared_rest, size_t sent) {
  const std::string host = c.http_address().substr(0, c.http_address().rfind(':'));
  const int port = std::stoi(c.http_address().substr(c.http_address().rfind(':') + 1));
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, host.c_str(), &addr.sin_addr);
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  const std::string head = "PATCH /v1/uploads/" + id + " HTTP/1.1\r\nHost: " + c.http_address() +
                           "\r\nAuthorization: Bearer " + c.client_token() +
                           "\r\nUpload-Offset: " + std::to_string(offset) +
                           "\r\nContent-Type: application/offset+octet-stream\r\nContent-Length: " +
                           std::to_string(declared_rest.size()) + "\r\n\r\n";
  const std::string wire = head + declared_rest.substr(0, sent);
  size_t done = 0;
  while (done < wire.size()) {
    const ssize_t n = send(fd, wire.data() + done, wire.size() - done, MSG_NOSIGNAL);
    ASSERT_GT(n, 0);
    done += static_cast<size_t>(n);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the server read them
  close(fd);
}

TEST(HttpGateway, UploadResumesAfterADroppedConnectionOverHttpAndGrpc) {
  const Subject& subject = small_subject();
  Gateway g = start_gateway({});
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  // Bytes enough for several gRPC chunks; the jobs stay QUEUED (no worker), so they need
  // not decode.
  std::string scan(3 << 20, '\0');
  std::mt19937 random(7);
  for (char& ch : scan) ch = static_cast<char>(random());
  const std::string landmarks = slurp(subject.landmarks);

  // HTTP: a third arrives, the link drops; the server kept what arrived.
  const std::string id = create_upload(*h, c.client_token(), scan, landmarks);
  const size_t third = scan.size() / 3;
  patch_and_drop(c, id, 0, scan, third);
  int64_t committed = -1;
  for (int i = 0; i < 100; ++i) {
    auto info = h->Get("/v1/uploads/" + id, bearer(c.client_token()));
    ASSERT_EQ(info->status, 200) << info->body;
    committed = std::stoll(info->get_header_value("Upload-Offset"));
    if (committed == static_cast<int64_t>(third)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(committed, static_cast<int64_t>(third)) << "the bytes that arrived are kept";
  // Resuming from anywhere but the committed offset is refused.
  auto wrong = patch(*h, c.client_token(), id, 0, scan.substr(0, 10));
  EXPECT_EQ(wrong->status, 409) << wrong->body;
  EXPECT_EQ(
      h->Post("/v1/uploads/" + id + "/finish", bearer(c.client_token()), "", "application/json")
          ->status,
      409);
  auto rest = patch(*h, c.client_token(), id, committed, scan.substr(third));
  ASSERT_EQ(rest->status, 200) << rest->body;
  EXPECT_EQ(rest->get_header_value("Upload-Offset"), std::to_string(scan.size()));
  auto done =
      h->Post("/v1/uploads/" + id + "/finish", bearer(c.client_token()), "", "application/json");
  ASSERT_EQ(done->status, 201) << done->body;
  const json job = json::parse(done->body)["job"];
  EXPECT_EQ(job["scan_sha256"], service::sha256_of(scan).value());
  EXPECT_EQ(done->get_header_value("Location"), "/v1/jobs/" + job["job_id"].get<std::string>());

  // gRPC: the same sessions. A first chunk on one channel, the rest on a new one.
  v1::SubmitJobHeader header;
  header.set_landmarks_json(landmarks);
  header.set_scan_size(static_cast<int64_t>(scan.size()));
  header.set_scan_sha256(service::sha256_of(scan).value());
  header.set_idempotency_key("grpc-resumed");
  std::string upload_id;
  {
    auto stub = c.job_stub();
    grpc::ClientContext ctx;
    prepare_call(ctx, c.client_token());
    v1::CreateUploadRequest req;
    *req.mutable_header() = header;
    v1::CreateUploadResponse resp;
    ASSERT_TRUE(stub->CreateUpload(&ctx, req, &resp).ok());
    upload_id = resp.upload().upload_id();
    grpc::ClientContext actx;
    prepare_call(actx, c.client_token());
    v1::AppendUploadRequest append;
    append.set_upload_id(upload_id);
    append.set_offset(0);
    append.set_chunk(scan.substr(0, std::min<size_t>(1 << 20, third)));
    v1::Upload after;
    ASSERT_TRUE(stub->AppendUpload(&actx, append, &after).ok());
  }  // the channel goes away
  auto stub = c.job_stub();
  grpc::ClientContext gctx;
  prepare_call(gctx, c.client_token());
  v1::GetUploadRequest get;
  get.set_upload_id(upload_id);
  v1::Upload where;
  ASSERT_TRUE(stub->GetUpload(&gctx, get, &where).ok());
  ASSERT_GT(where.committed_bytes(), 0);
  for (int64_t at = where.committed_bytes(); at < static_cast<int64_t>(scan.size());) {
    grpc::ClientContext actx;
    prepare_call(actx, c.client_token());
    v1::AppendUploadRequest append;
    append.set_upload_id(upload_id);
    append.set_offset(at);
    append.set_chunk(scan.substr(static_cast<size_t>(at), 1 << 20));
    v1::Upload after;
    const grpc::Status s = stub->AppendUpload(&actx, append, &after);
    ASSERT_TRUE(s.ok()) << s.error_message();
    at = after.committed_bytes();
  }
  grpc::ClientContext fctx;
  prepare_call(fctx, c.client_token());
  v1::FinishUploadRequest finish;
  finish.set_upload_id(upload_id);
  v1::SubmitJobResponse made;
  const grpc::Status s = stub->FinishUpload(&fctx, finish, &made);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(made.job().state(), v1::JOB_STATE_QUEUED);
  EXPECT_EQ(made.job().idempotency_key(), "grpc-resumed");
  // Both scans are one content-addressed blob.
  EXPECT_EQ(c.blob_count(), 1);
  EXPECT_EQ(c.temp_blob_count(), 0);
}

// The events of one stream: (event name, data) pairs.
std::vector<std::pair<std::string, std::string>> parse_events(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> events;
  size_t at = 0;
  while (at < text.size()) {
    const size_t end = text.find("\n\n", at);
    const std::string block = text.substr(at, end == std::string::npos ? end : end - at);
    at = end == std::string::npos ? text.size() : end + 2;
    std::string name, data;
    std::istringstream lines(block);
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("event: ", 0) == 0) name = line.substr(7);
      if (line.rfind("data: ", 0) == 0) data = line.substr(6);
    }
    if (!name.empty()) events.emplace_back(name, data);
  }
  return events;
}

TEST(HttpGateway, EventsCloseAtTheTerminalStateAndRangeDownloadsMatchTheDigest) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.pipeline_until = "decode";
  Gateway g = start_gateway(o, /*workers=*/1);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  const std::string id =
      submit_over_http(*h, c.client_token(), slurp(subject.scan), slurp(subject.landmarks));
  ASSERT_FALSE(id.empty());
  std::string stream;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = h->Get("/v1/jobs/" + id + "/events", bearer(c.client_token()),
                  [&](const char* data, size_t n) {
                    stream.append(data, n);
                    return true;
                  });
  ASSERT_TRUE(r) << "the stream did not end";
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(60));
  const auto events = parse_events(stream);
  ASSERT_GE(events.size(), 2u) << stream;
  EXPECT_EQ(events.back().first, "end");
  EXPECT_EQ(json::parse(events.back().second)["reason"], "terminal");
  const json last = json::parse(events[events.size() - 2].second);
  ASSERT_EQ(last["state"], "JOB_STATE_SUCCEEDED") << stream;
  EXPECT_EQ(json::parse(events.front().second)["job_id"], id);

  // Every artifact, in three Range requests, has its digest.
  ASSERT_FALSE(last["artifacts"].empty());
  for (const json& a : last["artifacts"]) {
    const std::string name = a["name"];
    const int64_t size = std::stoll(a["size"].get<std::string>());
    if (size < 3) continue;
    const std::string url = "/v1/jobs/" + id + "/artifacts/" + name;
    const int64_t cut1 = size / 3, cut2 = 2 * size / 3;
    std::string whole;
    for (const std::string& range :
         {"bytes=0-" + std::to_string(cut1 - 1),
          "bytes=" + std::to_string(cut1) + "-" + std::to_string(cut2 - 1),
          "bytes=-" + std::to_string(size - cut2)}) {
      httplib::Headers headers = bearer(c.client_token());
      headers.emplace("Range", range);
      auto part = h->Get(url, headers);
      ASSERT_TRUE(part);
      ASSERT_EQ(part->status, 206) << name << " " << range << ": " << part->body;
      whole += part->body;
    }
    EXPECT_EQ(service::sha256_of(whole).value(), a["sha256"]) << name;
    auto full = h->Get(url, bearer(c.client_token()));
    ASSERT_EQ(full->status, 200);
    EXPECT_EQ(full->get_header_value("X-Content-SHA256"), a["sha256"]);
    EXPECT_EQ(full->body, whole);
    httplib::Headers past = bearer(c.client_token());
    past.emplace("Range", "bytes=" + std::to_string(size) + "-");
    EXPECT_EQ(h->Get(url, past)->status, 416);
    EXPECT_EQ(h->Get(url, bearer(c.other_tenant_token()))->status, 404);
  }
  EXPECT_EQ(h->Get("/v1/jobs/" + id + "/artifacts/nothing.bin", bearer(c.client_token()))->status,
            404);
}

// An open connection to the gateway that sent `request` and read the answer's head and first
// bytes: an event stream it keeps open until destroyed.
class RawStream {
 public:
  RawStream(const Cluster& c, const std::string& path, const std::string& token) {
    const std::string& where = c.http_address();
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(std::stoi(where.substr(where.rfind(':') + 1))));
    inet_pton(AF_INET, where.substr(0, where.rfind(':')).c_str(), &addr.sin_addr);
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) return;
    const std::string req = "GET " + path + " HTTP/1.1\r\nHost: " + where +
                            "\r\nAuthorization: Bearer " + token + "\r\n\r\n";
    if (send(fd_, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size())) {
      return;
    }
    timeval timeout{10, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    char buf[4096];
    while (head_.find("\r\n\r\n") == std::string::npos) {
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) break;
      head_.append(buf, static_cast<size_t>(n));
    }
  }
  ~RawStream() {
    if (fd_ >= 0) close(fd_);
  }
  RawStream(const RawStream&) = delete;
  RawStream& operator=(const RawStream&) = delete;
  /// The answer's status line.
  std::string status_line() const { return head_.substr(0, head_.find("\r\n")); }

 private:
  int fd_ = -1;
  std::string head_;
};

// Event streams hold a thread each: the tenant's watch cap counts them with its gRPC WatchJob
// streams, and in all they take at most half the gateway's threads, so that plain calls are
// still answered while one client holds every stream it may.
TEST(HttpGateway, EventStreamsShareTheWatchCapAndLeaveThreadsForPlainCalls) {
  const Subject& subject = small_subject();
  ClusterOptions o;
  o.max_watch_streams_per_tenant = 2;
  Gateway g = start_gateway(o);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  const std::string scan = slurp(subject.scan), landmarks = slurp(subject.landmarks);
  const std::string job = submit_over_http(*h, c.client_token(), scan, landmarks);
  ASSERT_FALSE(job.empty());
  const std::string events = "/v1/jobs/" + job + "/events";

  // One gRPC WatchJob and one event stream use tenant A's two watch slots.
  auto stub = c.job_stub();
  grpc::ClientContext ctx;
  prepare_call(ctx, c.client_token());
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::WatchJobRequest req;
  req.set_job_id(job);
  auto grpc_watch = stub->WatchJob(&ctx, req);
  v1::Job first;
  ASSERT_TRUE(grpc_watch->Read(&first));
  RawStream sse(c, events, c.client_token());
  EXPECT_EQ(sse.status_line(), "HTTP/1.1 200 OK");
  auto third = h->Get(events, bearer(c.client_token()));
  ASSERT_TRUE(third);
  EXPECT_EQ(third->status, 429) << third->body;
  EXPECT_EQ(error_code(third), "RESOURCE_EXHAUSTED");

  // The operator (its own tenant's slots) takes the other streams the gateway allows: half of
  // its 8 threads, then 503; plain calls still get an answer.
  std::vector<std::unique_ptr<RawStream>> held;
  held.push_back(std::make_unique<RawStream>(c, events, c.operator_token()));
  held.push_back(std::make_unique<RawStream>(c, events, c.operator_token()));
  for (const auto& s : held) EXPECT_EQ(s->status_line(), "HTTP/1.1 200 OK");
  const std::string other_job =
      submit_over_http(*h, c.other_tenant_token(), scan, landmarks);  // plain calls answer
  ASSERT_FALSE(other_job.empty());
  RawStream fourth(c, "/v1/jobs/" + other_job + "/events", c.other_tenant_token());
  EXPECT_EQ(fourth.status_line(), "HTTP/1.1 200 OK");
  auto fifth = h->Get("/v1/jobs/" + other_job + "/events", bearer(c.other_tenant_token()));
  ASSERT_TRUE(fifth);
  EXPECT_EQ(fifth->status, 503) << fifth->body;
  auto plain = h->Get("/v1/jobs/" + other_job, bearer(c.other_tenant_token()));
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->status, 200);
  ctx.TryCancel();
}

// The gateway's answer for a path it has no route for.
bool is_no_route(const httplib::Result& r) {
  const json body = json::parse(r->body, nullptr, false);
  if (!body.is_object() || !body.contains("error")) return false;
  return body["error"].value("message", "").rfind("no route", 0) == 0;
}

// Every (method, path) of docs/http_api.json.
std::set<std::pair<std::string, std::string>> documented_routes() {
  const json doc = json::parse(slurp(std::string(SCANRIG_SOURCE_DIR) + "/docs/http_api.json"));
  EXPECT_EQ(doc.value("openapi", "").substr(0, 2), "3.");
  std::set<std::pair<std::string, std::string>> routes;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      std::string upper = method;
      for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      routes.insert({upper, path});
    }
  }
  return routes;
}

TEST(HttpGateway, OpenApiDocumentListsExactlyTheRoutesTheServerAnswers) {
  Gateway g = start_gateway({});
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  Cluster& c = *g.cluster;
  auto& h = g.client;
  const auto documented = documented_routes();
  ASSERT_FALSE(documented.empty());
  auto table = h->Get("/v1/routes");
  ASSERT_TRUE(table);
  ASSERT_EQ(table->status, 200);
  std::set<std::pair<std::string, std::string>> served;
  const json listed = json::parse(table->body);
  for (const json& r : listed["routes"]) {
    served.emplace(r["method"].get<std::string>(), r["path"].get<std::string>());
  }
  EXPECT_EQ(served, documented) << table->body;
  // Every documented route answers from a handler (with ids that name nothing), never the
  // "no route" of a path the server does not have.
  for (const auto& [method, path] : documented) {
    std::string concrete = path;
    for (size_t b; (b = concrete.find('{')) != std::string::npos;) {
      concrete.replace(b, concrete.find('}') - b + 1, "x1");
    }
    httplib::Request req;
    req.method = method;
    req.path = concrete;
    req.headers = bearer(c.operator_token());
    if (method == "POST" || method == "PATCH") {
      req.body = "{}";
      req.set_header("Content-Type", "application/json");
      req.set_header("Upload-Offset", "0");
    }
    auto r = h->send(req);
    ASSERT_TRUE(r) << method << " " << concrete;
    EXPECT_FALSE(is_no_route(r)) << method << " " << concrete << " is not routed: " << r->body;
  }
  auto unknown = h->Get("/v1/jobs/x1/nothing-here", bearer(c.operator_token()));
  EXPECT_EQ(unknown->status, 404);
  EXPECT_TRUE(is_no_route(unknown));
  EXPECT_EQ(json::parse(unknown->body)["error"]["message"],
            "no route GET /v1/jobs/x1/nothing-here");
}

}  // namespace
}  // namespace scanrig::testing
