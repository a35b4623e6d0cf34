#include "server/config.h"

#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/file_io.h"
#include "proto/contract/sha256.h"

namespace scanrig::service {
namespace fs = std::filesystem;
namespace {

using nlohmann::json;

template <typename T>
Status read_field(const json& obj, const char* key, T& out, const std::string& where) {
  if (!obj.contains(key)) return absl::OkStatus();
  try {
    out = obj.at(key).get<T>();
  } catch (const json::exception&) {
    return absl::InvalidArgumentError(where + "." + key + " has the wrong type");
  }
  return absl::OkStatus();
}

// A key the parser does not know is a typo or a setting of another version: refused, so that
// a deployment never runs with a setting it believes it has.
Status only_known(const json& obj, std::initializer_list<const char*> keys,
                  const std::string& where) {
  if (!obj.is_object()) return absl::InvalidArgumentError(where + " must be an object");
  for (const auto& [key, value] : obj.items()) {
    bool known = false;
    for (const char* k : keys) known = known || key == k;
    if (!known) {
      std::string list;
      for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
      return absl::InvalidArgumentError(where + ": unknown key '" + key + "' (known: " + list +
                                        ")");
    }
  }
  return absl::OkStatus();
}

Status read_tokens(const json& array, const std::string& where, std::vector<TokenEntry>& out) {
  if (!array.is_array()) return absl::InvalidArgumentError(where + " must be an array");
  for (const json& t : array) {
    SCANRIG_RETURN_IF_ERROR(only_known(t, {"token", "tenant", "role"}, where + "[]"));
    TokenEntry e;
    std::string role = "client";
    SCANRIG_RETURN_IF_ERROR(read_field(t, "token", e.token, where + "[]"));
    SCANRIG_RETURN_IF_ERROR(read_field(t, "tenant", e.tenant, where + "[]"));
    SCANRIG_RETURN_IF_ERROR(read_field(t, "role", role, where + "[]"));
    SCANRIG_ASSIGN_OR_RETURN(e.role, parse_role(role));
    out.push_back(std::move(e));
  }
  return absl::OkStatus();
}

std::string resolve(const std::string& base, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(base) / p).string();
}

Status write_private(const std::string& path, const std::string& content) {
  SCANRIG_RETURN_IF_ERROR(write_file(path, content));
  chmod(path.c_str(), 0600);
  return absl::OkStatus();
}

}  // namespace

StatusOr<std::vector<std::string>> embedded_worker_tls_args(const ServerConfig& config) {
  if (config.tls_cert_file.empty()) return std::vector<std::string>{};
  if (config.tls_embedded_ca_file.empty()) {
    return absl::FailedPreconditionError(
        "the front end serves TLS: the workers it starts need tls.embedded_workers.ca_file, "
        "the CA that signed tls.cert_file");
  }
  std::vector<std::string> args = {"--tls-ca", config.tls_embedded_ca_file};
  if (!config.tls_client_ca_file.empty()) {
    if (config.tls_embedded_cert_file.empty()) {
      return absl::FailedPreconditionError(
          "tls.client_ca_file asks workers for a certificate: the workers the front end starts "
          "need tls.embedded_workers.cert_file and key_file");
    }
    args.insert(args.end(), {"--tls-cert", config.tls_embedded_cert_file, "--tls-key",
                             config.tls_embedded_key_file});
  }
  return args;
}

StatusOr<Role> parse_role(std::string_view name) {
  if (name == "client") return Role::kClient;
  if (name == "operator") return Role::kOperator;
  if (name == "worker") return Role::kWorker;
  return absl::InvalidArgumentError("role '" + std::string(name) +
                                    "' is not client, operator or worker");
}

std::string_view role_name(Role role) {
  switch (role) {
    case Role::kClient:
      return "client";
    case Role::kOperator:
      return "operator";
    case Role::kWorker:
      return "worker";
  }
  return "?";
}

Status ServerConfig::validate() const {
  if (listen.empty()) return absl::InvalidArgumentError("listen is empty");
  if (worker_listen.empty()) return absl::InvalidArgumentError("worker_listen is empty");
  if (worker_listen == listen && listen.substr(listen.rfind(':') + 1) != "0") {
    return absl::InvalidArgumentError(
        "worker_listen must differ from listen (the worker service has its own server)");
  }
  if (data_dir.empty()) return absl::InvalidArgumentError("data_dir is empty");
  if (blob_store != "files" && blob_store != "postgres") {
    return absl::InvalidArgumentError("blob_store must be \"files\" or \"postgres\", not \"" +
                                      blob_store + "\"");
  }
  if (blob_store == "postgres" && database.empty()) {
    return absl::InvalidArgumentError("blob_store \"postgres\" needs a database");
  }
  if (blob_store == "postgres" && !blob_dir.empty()) {
    return absl::InvalidArgumentError("blob_dir is for blob_store \"files\" only");
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError("tls: set both cert_file and key_file, or neither");
  }
  if (tls_embedded_cert_file.empty() != tls_embedded_key_file.empty()) {
    return absl::InvalidArgumentError(
        "tls.embedded_workers: set both cert_file and key_file, or neither");
  }
  if (tokens.empty()) return absl::InvalidArgumentError("tokens: no token is configured");
  for (const auto& t : tokens) {
    if (t.token.size() < 16) {
      return absl::InvalidArgumentError("tokens: a token of tenant '" + t.tenant +
                                        "' is shorter than 16 characters");
    }
    if (t.tenant.empty()) return absl::InvalidArgumentError("tokens: a token has no tenant");
  }
  if (templates.empty()) return absl::InvalidArgumentError("templates: none configured");
  SCANRIG_RETURN_IF_ERROR(limits.validate());
  if (!http_listen.empty() && http_listen.rfind(':') == std::string::npos) {
    return absl::InvalidArgumentError("http.listen '" + http_listen + "' is not host:port");
  }
  if (http_threads < 4) return absl::InvalidArgumentError("http.threads must be at least 4");
  SCANRIG_RETURN_IF_ERROR(queue.validate());
  SCANRIG_RETURN_IF_ERROR(retention.validate());
  if (drain_grace_ms < 0) return absl::InvalidArgumentError("drain_grace_ms must be >= 0");
  return absl::OkStatus();
}

std::vector<std::string> ServerConfig::template_names() const {
  std::vector<std::string> names;
  for (const auto& t : templates) names.push_back(t.name);
  return names;
}

StatusOr<ServerConfig> load_config(const std::string& path) {
  const StatusOr<std::string> text = read_file(path);
  if (!text.ok()) return absl::NotFoundError("cannot read config file " + path);
  const json j = json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError("config file " + path + " is not a JSON object");
  }
  const std::string base = fs::path(path).parent_path().string();
  SCANRIG_RETURN_IF_ERROR(
      only_known(j,
                 {"listen", "worker_listen", "data_dir", "database", "blob_dir", "tls", "tokens",
                  "tokens_file", "templates", "limits", "queue", "retention", "drain_grace_ms",
                  "http", "metrics_listen", "blob_store"},
                 "config"));
  ServerConfig c;
  SCANRIG_RETURN_IF_ERROR(read_field(j, "listen", c.listen, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "worker_listen", c.worker_listen, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "data_dir", c.data_dir, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "database", c.database, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "blob_dir", c.blob_dir, "config"));
  c.blob_dir = resolve(base, c.blob_dir);
  SCANRIG_RETURN_IF_ERROR(read_field(j, "blob_store", c.blob_store, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "drain_grace_ms", c.drain_grace_ms, "config"));
  SCANRIG_RETURN_IF_ERROR(read_field(j, "metrics_listen", c.metrics_listen, "config"));
  c.data_dir = resolve(base, c.data_dir);
  if (j.contains("tls")) {
    const json& t = j["tls"];
    SCANRIG_RETURN_IF_ERROR(
        only_known(t, {"cert_file", "key_file", "client_ca_file", "embedded_workers"}, "tls"));
    SCANRIG_RETURN_IF_ERROR(read_field(t, "cert_file", c.tls_cert_file, "tls"));
    SCANRIG_RETURN_IF_ERROR(read_field(t, "key_file", c.tls_key_file, "tls"));
    SCANRIG_RETURN_IF_ERROR(read_field(t, "client_ca_file", c.tls_client_ca_file, "tls"));
    c.tls_cert_file = resolve(base, c.tls_cert_file);
    c.tls_key_file = resolve(base, c.tls_key_file);
    c.tls_client_ca_file = resolve(base, c.tls_client_ca_file);
    if (t.contains("embedded_workers")) {
      const json& e = t["embedded_workers"];
      const std::string where = "tls.embedded_workers";
      SCANRIG_RETURN_IF_ERROR(only_known(e, {"ca_file", "cert_file", "key_file"}, where));
      SCANRIG_RETURN_IF_ERROR(read_field(e, "ca_file", c.tls_embedded_ca_file, where));
      SCANRIG_RETURN_IF_ERROR(read_field(e, "cert_file", c.tls_embedded_cert_file, where));
      SCANRIG_RETURN_IF_ERROR(read_field(e, "key_file", c.tls_embedded_key_file, where));
      c.tls_embedded_ca_file = resolve(base, c.tls_embedded_ca_file);
      c.tls_embedded_cert_file = resolve(base, c.tls_embedded_cert_file);
      c.tls_embedded_key_file = resolve(base, c.tls_embedded_key_file);
    }
  }
  if (j.contains("http")) {
    const json& h = j["http"];
    SCANRIG_RETURN_IF_ERROR(only_known(
        h, {"listen", "threads", "cors_allowed_origins", "web_dir", "three_dir"}, "http"));
    SCANRIG_RETURN_IF_ERROR(read_field(h, "listen", c.http_listen, "http"));
    SCANRIG_RETURN_IF_ERROR(read_field(h, "threads", c.http_threads, "http"));
    SCANRIG_RETURN_IF_ERROR(read_field(h, "cors_allowed_origins", c.cors_allowed_origins, "http"));
    SCANRIG_RETURN_IF_ERROR(read_field(h, "web_dir", c.http_web_dir, "http"));
    SCANRIG_RETURN_IF_ERROR(read_field(h, "three_dir", c.http_three_dir, "http"));
    c.http_web_dir = resolve(base, c.http_web_dir);
    c.http_three_dir = resolve(base, c.http_three_dir);
  }
  if (j.contains("tokens")) SCANRIG_RETURN_IF_ERROR(read_tokens(j["tokens"], "tokens", c.tokens));
  if (j.contains("tokens_file")) {
    // The tokens kept apart from the rest (a Kubernetes Secret beside a ConfigMap).
    std::string file;
    SCANRIG_RETURN_IF_ERROR(read_field(j, "tokens_file", file, "config"));
    file = resolve(base, file);
    const StatusOr<std::string> tokens_text = read_file(file);
    if (!tokens_text.ok()) return absl::NotFoundError("cannot read tokens_file " + file);
    const json tokens = json::parse(*tokens_text, nullptr, false);
    if (tokens.is_discarded()) {
      return absl::InvalidArgumentError("tokens_file " + file + " is not JSON");
    }
    SCANRIG_RETURN_IF_ERROR(read_tokens(tokens, "tokens_file", c.tokens));
  }
  if (j.contains("templates")) {
    c.templates.clear();
    for (const json& t : j["templates"]) {
      SCANRIG_RETURN_IF_ERROR(only_known(t, {"name", "description"}, "templates[]"));
      TemplateEntry e;
      SCANRIG_RETURN_IF_ERROR(read_field(t, "name", e.name, "templates[]"));
      SCANRIG_RETURN_IF_ERROR(read_field(t, "description", e.description, "templates[]"));
      c.templates.push_back(std::move(e));
    }
  }
  if (j.contains("limits")) {
    const json& l = j["limits"];
    SCANRIG_RETURN_IF_ERROR(
        only_known(l,
                   {"max_scan_bytes", "max_landmarks", "max_landmarks_bytes", "max_settings_bytes",
                    "max_concurrent_uploads_per_tenant", "max_watch_streams_per_tenant",
                    "max_download_streams_per_tenant", "max_watch_ms", "upload_idle_timeout_ms",
                    "max_stored_bytes", "max_stored_bytes_per_tenant", "upload_session_idle_ms"},
                   "limits"));
    ServiceLimits& m = c.limits;
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_scan_bytes", m.max_scan_bytes, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_landmarks", m.max_landmarks, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_landmarks_bytes", m.max_landmarks_bytes, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_settings_bytes", m.max_settings_bytes, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_concurrent_uploads_per_tenant",
                                       m.max_concurrent_uploads_per_tenant, "limits"));
    SCANRIG_RETURN_IF_ERROR(
        read_field(l, "max_watch_streams_per_tenant", m.max_watch_streams_per_tenant, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_download_streams_per_tenant",
                                       m.max_download_streams_per_tenant, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_watch_ms", m.max_watch_ms, "limits"));
    SCANRIG_RETURN_IF_ERROR(
        read_field(l, "upload_idle_timeout_ms", m.upload_idle_timeout_ms, "limits"));
    SCANRIG_RETURN_IF_ERROR(
        read_field(l, "upload_session_idle_ms", m.upload_session_idle_ms, "limits"));
    SCANRIG_RETURN_IF_ERROR(read_field(l, "max_stored_bytes", m.max_stored_bytes, "limits"));
    SCANRIG_RETURN_IF_ERROR(
        read_field(l, "max_stored_bytes_per_tenant", m.max_stored_bytes_per_tenant, "limits"));
  }
  if (j.contains("retention")) {
    const json& r = j["retention"];
    SCANRIG_RETURN_IF_ERROR(
        only_known(r, {"files_ms", "records_ms", "sweep_interval_ms", "blob_grace_ms", "tenants"},
                   "retention"));
    RetentionSettings& s = c.retention;
    SCANRIG_RETURN_IF_ERROR(read_field(r, "files_ms", s.defaults.files_ms, "retention"));
    SCANRIG_RETURN_IF_ERROR(read_field(r, "records_ms", s.defaults.records_ms, "retention"));
    SCANRIG_RETURN_IF_ERROR(read_field(r, "sweep_interval_ms", s.sweep_interval_ms, "retention"));
    SCANRIG_RETURN_IF_ERROR(read_field(r, "blob_grace_ms", s.blob_grace_ms, "retention"));
    if (r.contains("tenants")) {
      if (!r["tenants"].is_object()) {
        return absl::InvalidArgumentError("retention.tenants must be an object of tenant names");
      }
      for (const auto& [tenant, t] : r["tenants"].items()) {
        RetentionPolicy p;
        const std::string where = "retention.tenants." + tenant;
        SCANRIG_RETURN_IF_ERROR(only_known(t, {"files_ms", "records_ms"}, where));
        SCANRIG_RETURN_IF_ERROR(read_field(t, "files_ms", p.files_ms, where));
        SCANRIG_RETURN_IF_ERROR(read_field(t, "records_ms", p.records_ms, where));
        s.tenants[tenant] = p;
      }
    }
  }
  if (j.contains("queue")) {
    const json& q = j["queue"];
    SCANRIG_RETURN_IF_ERROR(
        only_known(q,
                   {"lease_ttl_ms", "heartbeat_interval_ms", "sweep_interval_ms", "max_attempts",
                    "retry_base_ms", "retry_cap_ms", "max_lease_wait_ms", "poll_interval_ms"},
                   "queue"));
    QueueSettings& s = c.queue;
    SCANRIG_RETURN_IF_ERROR(read_field(q, "lease_ttl_ms", s.lease_ttl_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(
        read_field(q, "heartbeat_interval_ms", s.heartbeat_interval_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "sweep_interval_ms", s.sweep_interval_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "max_attempts", s.max_attempts, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "retry_base_ms", s.retry_base_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "retry_cap_ms", s.retry_cap_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "max_lease_wait_ms", s.max_lease_wait_ms, "queue"));
    SCANRIG_RETURN_IF_ERROR(read_field(q, "poll_interval_ms", s.poll_interval_ms, "queue"));
  }
  if (Status s = c.validate(); !s.ok()) {
    return absl::InvalidArgumentError("config file " + path + ": " + std::string(s.message()));
  }
  return c;
}

Status write_local_config(const std::string& path, const std::string& data_dir,
                          const std::string& listen) {
  const std::string client = random_hex(16), op = random_hex(16), worker = random_hex(16);
  json j = {{"listen", listen},
            {"data_dir", data_dir},
            {"tokens",
             {{{"token", client}, {"tenant", "local"}, {"role", "client"}},
              {{"token", op}, {"tenant", "ops"}, {"role", "operator"}},
              {{"token", worker}, {"tenant", "workers"}, {"role", "worker"}}}},
            {"worker_listen", "127.0.0.1:0"}};
  // Offer only the templates the embedded workers can build: makehuman needs its files.
  j["templates"] = json::array(
      {{{"name", "mannequin"}, {"description", ServerConfig{}.templates[0].description}}});
  const char* makehuman_dir = std::getenv("SCANRIG_MAKEHUMAN_DIR");
  if (makehuman_dir != nullptr && fs::is_directory(makehuman_dir)) {
    j["templates"].push_back(
        {{"name", "makehuman"}, {"description", ServerConfig{}.templates[1].description}});
  }
  const std::string dir = fs::path(path).parent_path().string();
  SCANRIG_RETURN_IF_ERROR(write_private(path, j.dump(2) + "\n"));
  SCANRIG_RETURN_IF_ERROR(write_private((fs::path(dir) / "client.token").string(), client + "\n"));
  SCANRIG_RETURN_IF_ERROR(write_private((fs::path(dir) / "operator.token").string(), op + "\n"));
  return write_private((fs::path(dir) / "worker.token").string(), worker + "\n");
}

Authenticator::Authenticator(const std::vector<TokenEntry>& tokens) {
  for (const auto& t : tokens) {
    by_digest_[sha256_of(t.token).value()] = Principal{TenantId(t.tenant), t.role};
  }
}

StatusOr<Principal> Authenticator::authenticate(std::string_view authorization) const {
  if (authorization.empty()) {
    return absl::UnauthenticatedError("missing 'authorization: Bearer <token>' metadata");
  }
  constexpr std::string_view kPrefix = "Bearer ";
  if (authorization.substr(0, kPrefix.size()) != kPrefix) {
    return absl::UnauthenticatedError("authorization metadata is not 'Bearer <token>'");
  }
  auto it = by_digest_.find(sha256_of(authorization.substr(kPrefix.size())).value());
  if (it == by_digest_.end()) return absl::UnauthenticatedError("unknown bearer token");
  return it->second;
}

}  // namespace scanrig::service
