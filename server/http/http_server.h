#pragma once
// An HTTP/1.1 server over cpp-httplib (Debian's libcpp-httplib-dev) for the front end's HTTP
// endpoints: routes by OpenAPI-style path templates, the table of those routes, a bounded
// thread pool, JSON error bodies in the project's error model (core/status.h codes mapped to
// HTTP statuses) and CORS from an allow-list. Generic: it knows nothing of jobs.
//
//   HttpServer http(HttpServerSettings{.listen = "127.0.0.1:0", .threads = 8});
//   http.route(HttpMethod::kGet, "/v1/jobs/{job_id}", [](HttpCall& call) {
//     call.res.set_content(call.path.at("job_id"), "text/plain");
//   });
//   SCANRIG_RETURN_IF_ERROR(http.start());   // binds, then serves on its own threads
//   std::string where = http.address();      // "127.0.0.1:<port>"
//   http.stop();                             // idempotent; also in the destructor
//
// Handlers run on the pool's threads, one request each; a handler that streams (a content
// provider) holds its thread until it returns, so such streams must be capped by the caller
// below `threads` and must end once stopping() is true.
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/status.h"

namespace httplib {
class Server;
class ContentReader;
struct Request;
struct Response;
}  // namespace httplib

namespace scanrig::service {

enum class HttpMethod { kGet, kPost, kPut, kPatch, kDelete };
std::string_view method_name(HttpMethod method);

struct HttpServerSettings {
  /// "host:port"; port 0 picks a free one (address() tells which).
  std::string listen = "127.0.0.1:0";
  /// Threads serving requests. Every open connection being served holds one, a long stream
  /// holds one for its whole life: more allows more slow clients at a few hundred KB each.
  int threads = 16;
  /// A request whose bytes stop arriving for this long is dropped, and so is a response the
  /// client stops reading; seconds.
  int read_timeout_s = 30;
  int write_timeout_s = 30;
  /// An idle keep-alive connection is closed after this long, seconds: it holds a thread.
  int keep_alive_timeout_s = 5;
  /// Largest request body read into memory, bytes (streamed bodies are the handler's).
  int64_t max_body_bytes = 4 << 20;
  /// PEM files; HTTPS when both are set.
  std::string tls_cert_file = {};
  std::string tls_key_file = {};
  /// Origins a browser may call from ("https://portal.example"); "*" allows any. Empty: no
  /// CORS headers, so browsers refuse cross-origin calls.
  std::vector<std::string> cors_allowed_origins = {};
  /// Request headers a preflight allows, besides the CORS-safelisted ones.
  std::vector<std::string> cors_allowed_headers = {"Authorization", "Content-Type", "Range",
                                                   "Upload-Offset", "Idempotency-Key"};
  /// Response headers scripts may read.
  std::vector<std::string> cors_exposed_headers = {"Upload-Offset", "Content-Range", "Location",
                                                   "Content-Length"};
  /// Folders of static files answered for GET and HEAD under a URL prefix ("/" for a web
  /// page, "/vendor/three/" for a library), before any route, the first matching prefix
  /// first. A path with a ".." segment is refused (404), so nothing outside a folder is
  /// served; a folder's "index.html" answers its own URL.
  struct StaticDir {
    std::string url_prefix;  ///< starts and ends with '/'
    std::string dir;         ///< an existing folder
  };
  std::vector<StaticDir> static_dirs = {};

  Status validate() const;
};

/// One request being answered. `body` is set for routes registered with kStreamed bodies:
/// the handler then reads the request body itself, piece by piece.
struct HttpCall {
  const httplib::Request& req;
  httplib::Response& res;
  std::map<std::string, std::string> path;  ///< the template's {names}, as sent
  const httplib::ContentReader* body = nullptr;
};

struct HttpRoute {
  HttpMethod method;
  std::string path_template;  ///< "/v1/jobs/{job_id}"
};

enum class HttpBody { kBuffered, kStreamed };

class HttpServer {
 public:
  using Handler = std::function<void(HttpCall&)>;

  explicit HttpServer(HttpServerSettings settings);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Registers a route before start(). `path_template` is an OpenAPI path: literal segments
  /// and whole-segment {name} parameters.
  void route(HttpMethod method, const std::string& path_template, Handler handler,
             HttpBody body = HttpBody::kBuffered);
  /// Every route registered, in registration order (what an API description must list).
  const std::vector<HttpRoute>& routes() const { return routes_; }

  /// Binds settings.listen and serves on the pool. Unavailable if the address is taken.
  Status start();
  /// Stops accepting, lets running handlers see stopping(), waits for them. Idempotent.
  void stop();
  bool stopping() const { return stopping_.load(); }
  /// "host:port" as bound (after start()).
  const std::string& address() const { return address_; }
  const HttpServerSettings& settings() const { return settings_; }

 private:
  void install_common_handlers();

  HttpServerSettings settings_;
  std::unique_ptr<httplib::Server> server_;
  std::vector<HttpRoute> routes_;
  std::string address_;
  std::atomic<bool> stopping_{false};
  std::thread listener_;
};

/// The HTTP status of an error code (Google's mapping: NOT_FOUND 404, RESOURCE_EXHAUSTED 429,
/// UNAUTHENTICATED 401, ...); OK is 200.
int http_status(absl::StatusCode code);
/// Answers with `status` as `{"error": {"code": "NOT_FOUND", "message": ...}}` and its HTTP
/// status.
void set_error(httplib::Response& res, const Status& status);
/// Answers 200 (or `http_status`) with a JSON body.
void set_json(httplib::Response& res, const std::string& json_text, int http_status = 200);

}  // namespace scanrig::service
