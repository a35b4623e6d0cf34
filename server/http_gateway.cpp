#include "server/http_gateway.h"

#include <google/protobuf/util/json_util.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>

#include "server/http/http_server.h"
#include "server/services.h"
#include "server/submit_header.h"

namespace scanrig::service {
namespace {

namespace v1 = scanrig::v1;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

// The proto3 JSON mapping, field names as in the .proto, every field present (int64 values
// are strings there, as the mapping says).
std::string to_json(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(m, &out, options);
  return out;
}

Status from_json(const std::string& text, google::protobuf::Message* m) {
  const auto s = google::protobuf::util::JsonStringToMessage(text, m);
  if (!s.ok()) {
    return absl::InvalidArgumentError("request body is not a " + m->GetTypeName() +
                                      " in JSON: " + std::string(s.message()));
  }
  return absl::OkStatus();
}

std::string job_json(const JobRecord& job) {
  v1::Job out;
  to_proto(job, &out);
  return to_json(out);
}

// A streamed request body, refused past `max_bytes` (the connection is then closed: the rest
// is not read).
StatusOr<std::string> read_body(HttpCall& call, int64_t max_bytes) {
  std::string body;
  bool too_long = false;
  (*call.body)([&](const char* data, size_t n) {
    if (static_cast<int64_t>(body.size() + n) > max_bytes) {
      too_long = true;
      return false;
    }
    body.append(data, n);
    return true;
  });
  if (too_long) {
    call.res.set_header("Connection", "close");
    return absl::ResourceExhaustedError("request body exceeds " + std::to_string(max_bytes) +
                                        " bytes");
  }
  return body;
}

std::string content_type_of(const std::string& name) {
  const auto ends = [&](std::string_view ext) {
    return name.size() >= ext.size() &&
           name.compare(name.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends(".glb")) return "model/gltf-binary";
  if (ends(".gltf")) return "model/gltf+json";
  if (ends(".json")) return "application/json";
  if (ends(".png")) return "image/png";
  if (ends(".ply") || ends(".obj") || ends(".txt")) return "text/plain";
  return "application/octet-stream";
}

std::string sse_event(const char* event, const std::string& data) {
  return std::string("event: ") + event + "\ndata: " + data + "\n\n";
}

}  // namespace

struct HttpGateway::Impl {
  ServiceDeps d;
  HttpServer http;
  int max_long_streams;
  std::atomic<int> long_streams{0};

  Impl(const ServiceDeps& deps, const HttpServerSettings& settings)
      : d(deps), http(settings), max_long_streams(std::max(settings.threads / 2, 1)) {}

  // One of the event streams and downloads, which hold a thread each; released when dropped.
  class LongStream {
   public:
    explicit LongStream(std::atomic<int>* n) : n_(n) {}
    LongStream(const LongStream&) = delete;
    LongStream& operator=(const LongStream&) = delete;
    ~LongStream() { n_->fetch_sub(1); }

   private:
    std::atomic<int>* n_;
  };
  StatusOr<std::shared_ptr<LongStream>> acquire_long_stream() {
    if (long_streams.fetch_add(1) >= max_long_streams) {
      long_streams.fetch_sub(1);
      return absl::UnavailableError("the HTTP gateway has " + std::to_string(max_long_streams) +
                                    " event streams and downloads open (its limit); retry later");
    }
    return std::make_shared<LongStream>(&long_streams);
  }

  // A handler behind the bearer-token check: client and operator tokens, as the JobService.
  using Authed = std::function<Status(HttpCall&, const Principal&)>;
  HttpServer::Handler authed(Authed handler) {
    return [this, handler](HttpCall& call) {
      auto who = authorize(call.req.get_header_value("Authorization"), d.auth,
                           {Role::kClient, Role::kOperator});
      if (!who.ok()) {
        call.res.set_header("WWW-Authenticate", "Bearer");
        return set_error(call.res, who.status());
      }
      if (Status s = handler(call, *who); !s.ok()) set_error(call.res, s);
    };
  }

  void add_routes();
  Status create_upload(HttpCall& call, const Principal& who);
  Status append_upload(HttpCall& call, const Principal& who);
  Status list_jobs(HttpCall& call, const Principal& who);
  Status watch_job(HttpCall& call, const Principal& who);
  Status download(HttpCall& call, const Principal& who);
};

void HttpGateway::Impl::add_routes() {
  http.route(HttpMethod::kPost, "/v1/uploads",
             authed([this](HttpCall& c, const Principal& w) { return create_upload(c, w); }),
             HttpBody::kStreamed);
  http.route(HttpMethod::kGet, "/v1/uploads/{upload_id}",
             authed([this](HttpCall& c, const Principal& who) -> Status {
               SCANRIG_ASSIGN_OR_RETURN(
                   UploadInfo info, d.upload_sessions.get(who, UploadId(c.path.at("upload_id"))));
               v1::Upload out;
               to_proto(info, &out);
               c.res.set_header("Upload-Offset", std::to_string(info.committed_bytes));
               set_json(c.res, to_json(out));
               return absl::OkStatus();
             }));
  http.route(HttpMethod::kPatch, "/v1/uploads/{upload_id}",
             authed([this](HttpCall& c, const Principal& w) { return append_upload(c, w); }),
             HttpBody::kStreamed);
  http.route(HttpMethod::kPost, "/v1/uploads/{upload_id}/finish",
             authed([this](HttpCall& c, const Principal& who) -> Status {
               SCANRIG_ASSIGN_OR_RETURN(
                   SubmitOutcome made,
                   d.upload_sessions.finish(who, UploadId(c.path.at("upload_id"))));
               v1::SubmitJobResponse out;
               to_proto(made.job, out.mutable_job());
               out.set_deduplicated(made.deduplicated);
               c.res.set_header("Location", "/v1/jobs/" + made.job.id.value());
               set_json(c.res, to_json(out), made.deduplicated ? 200 : 201);
               return absl::OkStatus();
             }));
  http.route(
      HttpMethod::kDelete, "/v1/uploads/{upload_id}",
      authed([this](HttpCall& c, const Principal& who) -> Status {
        SCANRIG_RETURN_IF_ERROR(d.upload_sessions.abort(who, UploadId(c.path.at("upload_id"))));
        c.res.status = 204;
        return absl::OkStatus();
      }));
  http.route(HttpMethod::kGet, "/v1/jobs",
             authed([this](HttpCall& c, const Principal& w) { return list_jobs(c, w); }));
  http.route(HttpMethod::kGet, "/v1/jobs/{job_id}",
             authed([this](HttpCall& c, const Principal& who) -> Status {
               SCANRIG_ASSIGN_OR_RETURN(JobRecord job,
                                        d.queue.get(who, JobId(c.path.at("job_id"))));
               set_json(c.res, job_json(job));
               return absl::OkStatus();
             }));
  http.route(HttpMethod::kPost, "/v1/jobs/{job_id}/cancel",
             authed([this](HttpCall& c, const Principal& who) -> Status {
               SCANRIG_ASSIGN_OR_RETURN(CancelOutcome outcome,
                                        d.queue.cancel(who, JobId(c.path.at("job_id"))));
               v1::CancelJobResponse out;
               to_proto(outcome.job, out.mutable_job());
               out.set_was_terminal(outcome.was_terminal);
               if (!outcome.was_terminal) spdlog::info("job={} cancelled", outcome.job.id.value());
               set_json(c.res, to_json(out));
               return absl::OkStatus();
             }));
  http.route(HttpMethod::kGet, "/v1/jobs/{job_id}/events",
             authed([this](HttpCall& c, const Principal& w) { return watch_job(c, w); }));
  http.route(HttpMethod::kGet, "/v1/jobs/{job_id}/artifacts/{name}",
             authed([this](HttpCall& c, const Principal& w) { return download(c, w); }));
  http.route(HttpMethod::kGet, "/v1/templates",
             authed([this](HttpCall& c, const Principal&) -> Status {
               v1::ListTemplatesResponse out;
               for (const auto& t : d.config.templates) {
                 auto* info = out.add_templates();
                 info->set_name(t.name);
                 info->set_description(t.description);
               }
               set_json(c.res, to_json(out));
               return absl::OkStatus();
             }));
  // The route table, unauthenticated (it is the API description's, nothing of a tenant's).
  http.route(HttpMethod::kGet, "/v1/routes", [this](HttpCall& c) {
    nlohmann::json routes = nlohmann::json::array();
    for (const HttpRoute& r : http.routes()) {
      routes.push_back({{"method", method_name(r.method)}, {"path", r.path_template}});
    }
    set_json(c.res, nlohmann::json{{"routes", routes}}.dump());
  });
}

Status HttpGateway::Impl::create_upload(HttpCall& call, const Principal& who) {
  if (d.draining.load()) return absl::UnavailableError("front end is draining");
  const ServiceLimits& limits = d.config.limits;
  // The header's text fields are capped by check_submit; this bounds what is read to get there.
  SCANRIG_ASSIGN_OR_RETURN(
      std::string body,
      read_body(call, limits.max_landmarks_bytes + limits.max_settings_bytes + (64 << 10)));
  v1::CreateUploadRequest req;
  SCANRIG_RETURN_IF_ERROR(from_json(body, req.mutable_header()));
  SCANRIG_ASSIGN_OR_RETURN(UploadCreated made,
                           d.upload_sessions.create(who, submit_spec_from_header(req.header())));
  v1::CreateUploadResponse out;
  if (made.existing_job) {
    to_proto(*made.existing_job, out.mutable_job());
    call.res.set_header("Location", "/v1/jobs/" + made.existing_job->id.value());
    set_json(call.res, to_json(out), 200);
    return absl::OkStatus();
  }
  to_proto(*made.upload, out.mutable_upload());
  call.res.set_header("Location", "/v1/uploads/" + made.upload->id.value());
  call.res.set_header("Upload-Offset", "0");
  set_json(call.res, to_json(out), 201);
  return absl::OkStatus();
}

// Appends the body as it arrives: what arrived before a dropped connection stays committed,
// and GET /v1/uploads/{id} says where to resume.
Status HttpGateway::Impl::append_upload(HttpCall& call, const Principal& who) {
  const UploadId id(call.path.at("upload_id"));
  const std::string offset_text = call.req.get_header_value("Upload-Offset");
  int64_t offset = -1;
  try {
    size_t used = 0;
    offset = std::stoll(offset_text, &used);
    if (used != offset_text.size()) offset = -1;
  } catch (const std::exception&) {
  }
  if (offset < 0) {
    return absl::InvalidArgumentError(
        "PATCH needs an Upload-Offset header: the upload's committed bytes, a number");
  }
  SCANRIG_ASSIGN_OR_RETURN(UploadInfo before, d.upload_sessions.get(who, id));
  if (call.req.has_header("Content-Length")) {
    const int64_t length = call.req.get_header_value<uint64_t>("Content-Length");
    if (offset + length > before.size) {
      call.res.set_header("Connection", "close");
      return absl::ResourceExhaustedError(
          "the body of " + std::to_string(length) + " bytes at offset " + std::to_string(offset) +
          " passes the scan's declared size of " + std::to_string(before.size) +
          " bytes; nothing was appended");
    }
  }
  Status appended = absl::OkStatus();
  {
    SCANRIG_ASSIGN_OR_RETURN(UploadAppender appender,
                             d.upload_sessions.begin_append(who, id, offset));
    (*call.body)([&](const char* data, size_t n) {
      appended = appender.append(std::string_view(data, n));
      return appended.ok();
    });
  }
  if (!appended.ok()) {
    call.res.set_header("Connection", "close");
    return appended;
  }
  SCANRIG_ASSIGN_OR_RETURN(UploadInfo info, d.upload_sessions.get(who, id));
  v1::Upload out;
  to_proto(info, &out);
  call.res.set_header("Upload-Offset", std::to_string(info.committed_bytes));
  set_json(call.res, to_json(out));
  return absl::OkStatus();
}

Status HttpGateway::Impl::list_jobs(HttpCall& call, const Principal& who) {
  std::optional<JobState> state;
  if (call.req.has_param("state")) {
    std::string name = call.req.get_param_value("state");
    if (name.rfind("JOB_STATE_", 0) != 0) name = "JOB_STATE_" + name;
    v1::JobState parsed = v1::JOB_STATE_UNSPECIFIED;
    if (!v1::JobState_Parse(name, &parsed)) {
      return absl::InvalidArgumentError(
          "state must be QUEUED, RUNNING, SUCCEEDED, FAILED or CANCELLED");
    }
    if (parsed != v1::JOB_STATE_UNSPECIFIED) state = static_cast<JobState>(parsed);
  }
  int page_size = 0;
  if (call.req.has_param("page_size")) {
    try {
      page_size = std::stoi(call.req.get_param_value("page_size"));
    } catch (const std::exception&) {
      return absl::InvalidArgumentError("page_size must be a number");
    }
  }
  std::string next;
  SCANRIG_ASSIGN_OR_RETURN(auto jobs, d.queue.list(who, state, page_size,
                                                   call.req.get_param_value("page_token"), &next));
  v1::ListJobsResponse out;
  for (const auto& j : jobs) to_proto(j, out.add_jobs());
  out.set_next_page_token(next);
  set_json(call.res, to_json(out));
  return absl::OkStatus();
}

// Server-Sent Events: the job now, then after every change of state or progress, closed after
// the terminal state (sent last), at max_watch_ms, or when the front end drains.
Status HttpGateway::Impl::watch_job(HttpCall& call, const Principal& who) {
  SCANRIG_ASSIGN_OR_RETURN(StreamSlots::Slot slot, d.watches.acquire(who.tenant));
  SCANRIG_ASSIGN_OR_RETURN(JobRecord job, d.queue.get(who, JobId(call.path.at("job_id"))));
  SCANRIG_ASSIGN_OR_RETURN(auto guard, acquire_long_stream());
  struct Watch {
    StreamSlots::Slot slot;
    std::shared_ptr<LongStream> guard;
    Principal who;
    JobRecord last;
    bool sent_first = false;
    uint64_t version = 0;
    steady_clock::time_point give_up, last_write;
  };
  auto w = std::make_shared<Watch>();
  w->slot = std::move(slot);
  w->guard = std::move(guard);
  w->who = who;
  w->last = std::move(job);
  w->version = d.queue.version();
  w->give_up = steady_clock::now() + milliseconds(d.config.limits.max_watch_ms);
  call.res.set_header("Cache-Control", "no-cache");
  call.res.set_header("X-Accel-Buffering", "no");  // proxies must not hold events back
  call.res.set_chunked_content_provider(
      "text/event-stream", [this, w](size_t, httplib::DataSink& sink) {
        auto send = [&](const std::string& text) {
          w->last_write = steady_clock::now();
          return sink.write(text.data(), text.size());
        };
        auto end = [&](const std::string& reason) {
          send(sse_event("end", nlohmann::json{{"reason", reason}}.dump()));
          sink.done();
          return true;
        };
        if (!w->sent_first) {
          w->sent_first = true;
          if (!send(sse_event("job", job_json(w->last)))) return false;
          if (is_terminal(w->last.state)) return end("terminal");
          return true;
        }
        if (http.stopping() || d.draining.load()) return end("draining");
        if (steady_clock::now() > w->give_up) return end("max_watch_ms");
        // At most a second per call, so that stopping and the deadline are seen in time.
        w->version = d.queue.wait_for_change(w->version, 1000);
        auto now = d.queue.get(w->who, w->last.id);
        if (!now.ok()) {
          send(sse_event("error",
                         nlohmann::json{{"code", absl::StatusCodeToString(now.status().code())},
                                        {"message", now.status().message()}}
                             .dump()));
          sink.done();
          return true;
        }
        const bool changed = now->updated_ms != w->last.updated_ms || now->state != w->last.state ||
                             now->fraction != w->last.fraction || now->stage != w->last.stage;
        if (changed) {
          w->last = std::move(*now);
          if (!send(sse_event("job", job_json(w->last)))) return false;
          if (is_terminal(w->last.state)) return end("terminal");
        } else if (steady_clock::now() - w->last_write > std::chrono::seconds(15)) {
          // A comment line: keeps proxies from timing the stream out, and finds a client
          // that went away (the write fails) so its thread and slot come back.
          if (!send(": keep-alive\n\n")) return false;
        }
        return true;
      });
  return absl::OkStatus();
}

// One artifact's bytes; a single or multiple Range is answered 206 by the library, a range
// outside the artifact 416. ETag and X-Content-SHA256 carry the digest.
Status HttpGateway::Impl::download(HttpCall& call, const Principal& who) {
  const std::string& name = call.path.at("name");
  SCANRIG_ASSIGN_OR_RETURN(ArtifactRecord artifact,
                           d.queue.artifact(who, JobId(call.path.at("job_id")), name));
  const int64_t size = artifact.size;
  // Check every range against the size (the library does not), clamping an end past it as
  // RFC 9110 says; the request's ranges are the library's to serve from.
  auto& ranges = const_cast<httplib::Ranges&>(call.req.ranges);
  for (auto& [first, last] : ranges) {
    const bool suffix = first < 0;
    if ((suffix && (last <= 0 || size == 0)) || (!suffix && first >= size) ||
        (!suffix && last >= 0 && last < first)) {
      call.res.set_header("Content-Range", "bytes */" + std::to_string(size));
      return absl::OutOfRangeError("range outside the artifact's " + std::to_string(size) +
                                   " bytes");
    }
    if (!suffix && last >= size) last = size - 1;
    if (suffix && last > size) last = size;
  }
  SCANRIG_ASSIGN_OR_RETURN(StreamSlots::Slot slot, d.downloads.acquire(who.tenant));
  SCANRIG_ASSIGN_OR_RETURN(auto guard, acquire_long_stream());
  auto reader = d.blobs.open(artifact.digest);
  if (!reader.ok()) {
    return absl::DataLossError("artifact '" + artifact.name + "' is missing from the blob store");
  }
  call.res.set_header("ETag", "\"" + artifact.digest.value() + "\"");
  call.res.set_header("X-Content-SHA256", artifact.digest.value());
  call.res.set_header("Accept-Ranges", "bytes");
  if (size == 0) {
    call.res.set_content("", content_type_of(name));
    return absl::OkStatus();
  }
  struct Download {
    StreamSlots::Slot slot;
    std::shared_ptr<LongStream> guard;
    std::unique_ptr<BlobReader> reader;
    int64_t position = 0;
  };
  auto dl = std::make_shared<Download>();
  dl->slot = std::move(slot);
  dl->guard = std::move(guard);
  dl->reader = std::move(*reader);
  call.res.set_content_provider(static_cast<size_t>(size), content_type_of(name),
                                [dl](size_t offset, size_t length, httplib::DataSink& sink) {
                                  if (static_cast<int64_t>(offset) != dl->position) {
                                    if (!dl->reader->seek(static_cast<int64_t>(offset)).ok())
                                      return false;
                                    dl->position = static_cast<int64_t>(offset);
                                  }
                                  auto piece =
                                      dl->reader->read(std::min<size_t>(length, kChunkBytes));
                                  if (!piece.ok() || piece->empty()) return false;
                                  dl->position += static_cast<int64_t>(piece->size());
                                  return sink.write(piece->data(), piece->size());
                                });
  return absl::OkStatus();
}

HttpGateway::HttpGateway(const ServiceDeps& deps, const HttpServerSettings& settings)
    : impl_(std::make_unique<Impl>(deps, settings)) {
  impl_->add_routes();
}

HttpGateway::~HttpGateway() { stop(); }

Status HttpGateway::start() { return impl_->http.start(); }

void HttpGateway::stop() { impl_->http.stop(); }

const std::string& HttpGateway::address() const { return impl_->http.address(); }

const std::vector<HttpRoute>& HttpGateway::routes() const { return impl_->http.routes(); }

}  // namespace scanrig::service
