#include "server/http/http_server.h"

#include <httplib.h>
#include <spdlog/spdlog.h>

#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>

namespace scanrig::service {
namespace {

// "/v1/jobs/{job_id}" -> "/v1/jobs/([^/]+)" and {"job_id"}; literal characters are escaped.
std::string template_regex(const std::string& path_template, std::vector<std::string>* names) {
  std::string out;
  for (size_t i = 0; i < path_template.size(); ++i) {
    const char c = path_template[i];
    if (c == '{') {
      const size_t end = path_template.find('}', i);
      names->push_back(path_template.substr(i + 1, end - i - 1));
      out += "([^/]+)";
      i = end;
    } else if (std::string_view(".^$|()[]*+?\\").find(c) != std::string_view::npos) {
      out += '\\';
      out += c;
    } else {
      out += c;
    }
  }
  return out;
}

bool valid_template(const std::string& t) {
  static const std::regex shape(R"(^(/([A-Za-z0-9._~-]+|\{[A-Za-z_][A-Za-z0-9_]*\}))+$)");
  return std::regex_match(t, shape);
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

bool origin_allowed(const std::vector<std::string>& allowed, const std::string& origin) {
  return std::any_of(allowed.begin(), allowed.end(),
                     [&](const std::string& a) { return a == "*" || a == origin; });
}

}  // namespace

std::string_view method_name(HttpMethod method) {
  switch (method) {
    case HttpMethod::kGet:
      return "GET";
    case HttpMethod::kPost:
      return "POST";
    case HttpMethod::kPut:
      return "PUT";
    case HttpMethod::kPatch:
      return "PATCH";
    case HttpMethod::kDelete:
      return "DELETE";
  }
  return "?";
}

Status HttpServerSettings::validate() const {
  if (listen.rfind(':') == std::string::npos) {
    return absl::InvalidArgumentError("http listen address '" + listen + "' is not host:port");
  }
  if (threads < 2) return absl::InvalidArgumentError("http threads must be at least 2");
  if (read_timeout_s <= 0 || write_timeout_s <= 0 || keep_alive_timeout_s <= 0) {
    return absl::InvalidArgumentError("http timeouts must be positive");
  }
  if (max_body_bytes <= 0) return absl::InvalidArgumentError("http max_body_bytes must be > 0");
  for (const StaticDir& s : static_dirs) {
    if (s.url_prefix.empty() || s.url_prefix.front() != '/' || s.url_prefix.back() != '/') {
      return absl::InvalidArgumentError("static files' URL prefix '" + s.url_prefix +
                                        "' must start and end with '/'");
    }
    std::error_code ec;
    if (!std::filesystem::is_directory(s.dir, ec)) {
      return absl::InvalidArgumentError("static files' folder '" + s.dir + "' (for " +
                                        s.url_prefix + ") is not a folder");
    }
  }
  return absl::OkStatus();
}

int http_status(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kOk:
      return 200;
    case absl::StatusCode::kInvalidArgument:
      return 400;
    case absl::StatusCode::kFailedPrecondition:
      return 409;
    case absl::StatusCode::kOutOfRange:
      return 416;
    case absl::StatusCode::kUnauthenticated:
      return 401;
    case absl::StatusCode::kPermissionDenied:
      return 403;
    case absl::StatusCode::kNotFound:
      return 404;
    case absl::StatusCode::kAborted:
      return 409;
    case absl::StatusCode::kAlreadyExists:
      return 409;
    case absl::StatusCode::kResourceExhausted:
      return 429;
    case absl::StatusCode::kCancelled:
      return 499;
    case absl::StatusCode::kUnimplemented:
      return 501;
    case absl::StatusCode::kUnavailable:
      return 503;
    case absl::StatusCode::kDeadlineExceeded:
      return 504;
    case absl::StatusCode::kDataLoss:
    case absl::StatusCode::kUnknown:
    case absl::StatusCode::kInternal:
    default:
      return 500;
  }
}

void set_error(httplib::Response& res, const Status& status) {
  const nlohmann::json body = {
      {"error",
       {{"code", absl::StatusCodeToString(status.code())}, {"message", status.message()}}}};
  res.status = http_status(status.code());
  res.set_content(body.dump(), "application/json");
}

void set_json(httplib::Response& res, const std::string& json_text, int status) {
  res.status = status;
  res.set_content(json_text, "application/json");
}

HttpServer::HttpServer(HttpServerSettings settings) : settings_(std::move(settings)) {
  if (!settings_.tls_cert_file.empty() && !settings_.tls_key_file.empty()) {
    server_ = std::make_unique<httplib::SSLServer>(settings_.tls_cert_file.c_str(),
                                                   settings_.tls_key_file.c_str());
  } else {
    server_ = std::make_unique<httplib::Server>();
  }
  const int threads = std::max(settings_.threads, 2);
  server_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  server_->set_read_timeout(settings_.read_timeout_s, 0);
  server_->set_write_timeout(settings_.write_timeout_s, 0);
  server_->set_keep_alive_timeout(settings_.keep_alive_timeout_s);
  server_->set_payload_max_length(static_cast<size_t>(settings_.max_body_bytes));
  // The library's default also sets SO_REUSEPORT, which would let a second server bind a
  // port in use and share its connections: keep SO_REUSEADDR only (restarts bind at once).
  server_->set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  install_common_handlers();
  // The library's own table lacks some of the types a web page loads (modules, WebAssembly,
  // glTF); a browser refuses a module script or streaming WebAssembly with the wrong one.
  for (const auto& [ext, type] :
       std::initializer_list<std::pair<const char*, const char*>>{{"html", "text/html"},
                                                                  {"js", "text/javascript"},
                                                                  {"mjs", "text/javascript"},
                                                                  {"css", "text/css"},
                                                                  {"json", "application/json"},
                                                                  {"wasm", "application/wasm"},
                                                                  {"png", "image/png"},
                                                                  {"svg", "image/svg+xml"},
                                                                  {"glb", "model/gltf-binary"},
                                                                  {"gltf", "model/gltf+json"}}) {
    server_->set_file_extension_and_mimetype_mapping(ext, type);
  }
  // Static files go out as they are, not compressed: the library compresses a body with
  // brotli at its highest quality, which takes seconds for three.js's 1.5 MB module under
  // load (a web page's first load waited 10 s for it). It does not compress a response of
  // known length from a content provider, so the file read is handed over as one.
  server_->set_file_request_handler([](const httplib::Request&, httplib::Response& res) {
    auto body = std::make_shared<std::string>(std::move(res.body));
    res.body.clear();
    const std::string type = res.get_header_value("Content-Type");
    res.headers.erase("Content-Type");
    res.set_content_provider(
        body->size(), type, [body](size_t offset, size_t length, httplib::DataSink& sink) {
          return sink.write(body->data() + offset, std::min(length, body->size() - offset));
        });
  });
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::install_common_handlers() {
  // CORS: allowed origins get the headers on every answer; a preflight (OPTIONS) is answered
  // here, before routing, for any path.
  server_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    const std::string origin = req.get_header_value("Origin");
    const bool allowed = !origin.empty() && origin_allowed(settings_.cors_allowed_origins, origin);
    if (allowed) {
      res.set_header("Access-Control-Allow-Origin", origin);
      res.set_header("Vary", "Origin");
      res.set_header("Access-Control-Expose-Headers", joined(settings_.cors_exposed_headers));
    }
    if (req.method != "OPTIONS") return httplib::Server::HandlerResponse::Unhandled;
    if (!allowed) {
      set_error(res, absl::PermissionDeniedError("origin '" + origin.substr(0, 200) +
                                                 "' is not in the CORS allow-list"));
      return httplib::Server::HandlerResponse::Handled;
    }
    res.status = 204;
    res.set_header("Access-Control-Allow-Methods", "GET, POST, PUT, PATCH, DELETE, OPTIONS");
    res.set_header("Access-Control-Allow-Headers", joined(settings_.cors_allowed_headers));
    res.set_header("Access-Control-Max-Age", "600");
    return httplib::Server::HandlerResponse::Handled;
  });
  // Errors the library itself answers (no route, malformed request, body too large) get the
  // same JSON body as the handlers' errors; the handlers' own error bodies are kept.
  server_->set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request& req,
                                                                     httplib::Response& res) {
    if (!res.body.empty() || res.content_length_ > 0) {
      return httplib::Server::HandlerResponse::Unhandled;
    }
    if (res.status == 404) {
      set_error(res, absl::NotFoundError("no route " + req.method + " " + req.path.substr(0, 200)));
    } else if (res.status == 413) {
      set_error(res, absl::ResourceExhaustedError("request body too large"));
      res.status = 413;
    } else {
      const int status = res.status;
      set_error(res, absl::InvalidArgumentError("HTTP " + std::to_string(status)));
      res.status = status;
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  server_->set_exception_handler(
      [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown exception";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        spdlog::error("http {} {}: {}", req.method, req.path, what);
        set_error(res, absl::InternalError("internal error"));
      });
}

void HttpServer::route(HttpMethod method, const std::string& path_template, Handler handler,
                       HttpBody body) {
  if (!valid_template(path_template)) {
    spdlog::critical("invalid HTTP route template '{}'", path_template);
    std::abort();  // a programmer error: templates are literals in the code
  }
  std::vector<std::string> names;
  const std::string pattern = template_regex(path_template, &names);
  routes_.push_back({method, path_template});
  auto with_params = [names](const httplib::Request& req) {
    std::map<std::string, std::string> path;
    for (size_t i = 0; i < names.size() && i + 1 < req.matches.size(); ++i) {
      path[names[i]] = req.matches[i + 1].str();
    }
    return path;
  };
  if (body == HttpBody::kStreamed) {
    auto h = [handler, with_params](const httplib::Request& req, httplib::Response& res,
                                    const httplib::ContentReader& reader) {
      HttpCall call{req, res, with_params(req), &reader};
      handler(call);
    };
    switch (method) {
      case HttpMethod::kPost:
        server_->Post(pattern, h);
        return;
      case HttpMethod::kPut:
        server_->Put(pattern, h);
        return;
      case HttpMethod::kPatch:
        server_->Patch(pattern, h);
        return;
      default:
        spdlog::critical("a streamed body on {} {}", method_name(method), path_template);
        std::abort();
    }
  }
  auto h = [handler, with_params](const httplib::Request& req, httplib::Response& res) {
    HttpCall call{req, res, with_params(req), nullptr};
    handler(call);
  };
  switch (method) {
    case HttpMethod::kGet:
      server_->Get(pattern, h);
      break;
    case HttpMethod::kPost:
      server_->Post(pattern, h);
      break;
    case HttpMethod::kPut:
      server_->Put(pattern, h);
      break;
    case HttpMethod::kPatch:
      server_->Patch(pattern, h);
      break;
    case HttpMethod::kDelete:
      server_->Delete(pattern, h);
      break;
  }
}

Status HttpServer::start() {
  SCANRIG_RETURN_IF_ERROR(settings_.validate());
  if (!server_->is_valid()) {
    return absl::InvalidArgumentError("cannot load the HTTPS certificate " +
                                      settings_.tls_cert_file + " or its key");
  }
  for (const auto& s : settings_.static_dirs) {
    // The library answers these before routing, refusing ".." segments in the path.
    if (!server_->set_mount_point(s.url_prefix, s.dir, {{"Cache-Control", "no-cache"}})) {
      return absl::InvalidArgumentError("cannot serve the folder " + s.dir);
    }
  }
  const size_t colon = settings_.listen.rfind(':');
  std::string host = settings_.listen.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  int port = 0;
  try {
    port = std::stoi(settings_.listen.substr(colon + 1));
  } catch (const std::exception&) {
    return absl::InvalidArgumentError("http listen port in '" + settings_.listen +
                                      "' is not a number");
  }
  if (port == 0) {
    port = server_->bind_to_any_port(host);
    if (port <= 0) return absl::UnavailableError("cannot listen on " + settings_.listen);
  } else if (!server_->bind_to_port(host, port)) {
    return absl::UnavailableError("cannot listen on " + settings_.listen +
                                  " (address in use or invalid)");
  }
  address_ = settings_.listen.substr(0, colon) + ":" + std::to_string(port);
  listener_ = std::thread([this] { server_->listen_after_bind(); });
  // stop() only reaches a server that is running: wait for the listener to get there.
  while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return absl::OkStatus();
}

void HttpServer::stop() {
  if (stopping_.exchange(true)) return;
  server_->stop();
  if (listener_.joinable()) listener_.join();
}

}  // namespace scanrig::service
