// The HTTP server wrapper on 127.0.0.1: template routes and their parameters, the route table,
// the error model as JSON, CORS from the allow-list, static files.
#include "server/http/http_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace scanrig::service {
namespace {

struct Started {
  std::unique_ptr<HttpServer> server;
  std::unique_ptr<httplib::Client> client;
};

Started start_with_routes(HttpServerSettings settings) {
  Started s;
  s.server = std::make_unique<HttpServer>(std::move(settings));
  s.server->route(HttpMethod::kGet, "/v1/things/{thing_id}/parts/{part}", [](HttpCall& call) {
    set_json(
        call.res,
        nlohmann::json{{"thing", call.path.at("thing_id")}, {"part", call.path.at("part")}}.dump());
  });
  s.server->route(HttpMethod::kDelete, "/v1/things/{thing_id}", [](HttpCall& call) {
    set_error(call.res, absl::NotFoundError("no thing " + call.path.at("thing_id")));
  });
  s.server->route(
      HttpMethod::kPost, "/v1/echo",
      [](HttpCall& call) {
        std::string body;
        (*call.body)([&](const char* data, size_t n) {
          body.append(data, n);
          return true;
        });
        set_json(call.res, nlohmann::json{{"bytes", body.size()}}.dump());
      },
      HttpBody::kStreamed);
  EXPECT_TRUE(s.server->start().ok());
  s.client = std::make_unique<httplib::Client>("http://" + s.server->address());
  return s;
}

TEST(HttpServer, RoutesByTemplateAndListsThem) {
  Started s = start_with_routes({});
  auto r = s.client->Get("/v1/things/t-1/parts/wheel.2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const auto body = nlohmann::json::parse(r->body);
  EXPECT_EQ(body["thing"], "t-1");
  EXPECT_EQ(body["part"], "wheel.2");
  // A parameter is one whole segment: no match across a '/'.
  auto deeper = s.client->Get("/v1/things/a/b/parts/c");
  ASSERT_TRUE(deeper);
  EXPECT_EQ(deeper->status, 404);
  auto echo = s.client->Post("/v1/echo", std::string(100'000, 'x'), "application/octet-stream");
  ASSERT_TRUE(echo);
  EXPECT_EQ(nlohmann::json::parse(echo->body)["bytes"], 100'000);
  ASSERT_EQ(s.server->routes().size(), 3u);
  EXPECT_EQ(s.server->routes()[0].path_template, "/v1/things/{thing_id}/parts/{part}");
  EXPECT_EQ(method_name(s.server->routes()[1].method), "DELETE");
}

TEST(HttpServer, ErrorsAreJsonWithTheMappedStatus) {
  Started s = start_with_routes({});
  auto missing = s.client->Delete("/v1/things/42");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  auto body = nlohmann::json::parse(missing->body);
  EXPECT_EQ(body["error"]["code"], "NOT_FOUND");
  EXPECT_EQ(body["error"]["message"], "no thing 42");
  auto no_route = s.client->Get("/nowhere");
  ASSERT_TRUE(no_route);
  EXPECT_EQ(no_route->status, 404);
  EXPECT_EQ(nlohmann::json::parse(no_route->body)["error"]["message"], "no route GET /nowhere");
  EXPECT_EQ(http_status(absl::StatusCode::kUnauthenticated), 401);
  EXPECT_EQ(http_status(absl::StatusCode::kPermissionDenied), 403);
  EXPECT_EQ(http_status(absl::StatusCode::kResourceExhausted), 429);
  EXPECT_EQ(http_status(absl::StatusCode::kInvalidArgument), 400);
}

TEST(HttpServer, CorsOnlyForAllowedOrigins) {
  Started s = start_with_routes({.cors_allowed_origins = {"https://portal.example"}});
  auto ok = s.client->Get("/v1/things/a/parts/b", {{"Origin", "https://portal.example"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->get_header_value("Access-Control-Allow-Origin"), "https://portal.example");
  auto other = s.client->Get("/v1/things/a/parts/b", {{"Origin", "https://evil.example"}});
  ASSERT_TRUE(other);
  EXPECT_FALSE(other->has_header("Access-Control-Allow-Origin"));
  auto preflight = s.client->Options("/v1/things/a", {{"Origin", "https://portal.example"},
                                                      {"Access-Control-Request-Method", "DELETE"}});
  ASSERT_TRUE(preflight);
  EXPECT_EQ(preflight->status, 204);
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Methods").find("DELETE"),
            std::string::npos);
  auto refused = s.client->Options("/v1/things/a", {{"Origin", "https://evil.example"}});
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 403);
}

TEST(HttpServer, SettingsAreChecked) {
  EXPECT_TRUE(HttpServerSettings{}.validate().ok());
  EXPECT_FALSE(HttpServerSettings{.listen = "no-port"}.validate().ok());
  EXPECT_FALSE(HttpServerSettings{.threads = 1}.validate().ok());
  HttpServer a({});
  ASSERT_TRUE(a.start().ok());
  HttpServer b({.listen = a.address()});
  EXPECT_EQ(b.start().code(), absl::StatusCode::kUnavailable);
}

// The status line of a request sent byte for byte as given (a client library would normalise
// the path first).
std::string raw_status(const std::string& address, const std::string& target) {
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(port));
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof(to)) != 0) {
    close(fd);
    return "no connection";
  }
  const std::string request =
      "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  (void)!write(fd, request.data(), request.size());
  std::string answer;
  char buf[4096];
  for (ssize_t n; (n = read(fd, buf, sizeof(buf))) > 0;) answer.append(buf, n);
  close(fd);
  return answer.substr(0, answer.find("\r\n"));
}

TEST(HttpServer, ServesStaticFoldersWithTheirTypesAndNothingOutside) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(::testing::TempDir()) / "http_static";
  fs::remove_all(root);
  fs::create_directories(root / "web" / "pages");
  fs::create_directories(root / "lib" / "build");
  const auto put = [](const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  };
  // Large enough for the library to compress it, were it compressing files.
  const std::string script = "export const x = '" + std::string(20'000, 'x') + "';";
  put(root / "web" / "index.html", "<!doctype html>home");
  put(root / "web" / "pages" / "app.js", script);
  put(root / "lib" / "build" / "lib.module.js", "export const y = 2;");
  put(root / "lib" / "decoder.wasm", std::string("\0asm", 4));
  put(root / "lib" / "model.glb", "glTF");
  put(root / "secret.txt", "outside every folder");
  Started s = start_with_routes(
      {.static_dirs = {{"/vendor/lib/", (root / "lib").string()}, {"/", (root / "web").string()}}});
  const auto get = [&](const std::string& path) { return s.client->Get(path); };
  s.client->set_decompress(false);  // what the server sent, as it sent it
  struct Expect {
    std::string path, type, body;
  };
  for (const Expect& e : std::vector<Expect>{
           {"/", "text/html", "<!doctype html>home"},
           {"/index.html", "text/html", "<!doctype html>home"},
           {"/pages/app.js", "text/javascript", script},
           {"/vendor/lib/build/lib.module.js", "text/javascript", "export const y = 2;"},
           {"/vendor/lib/decoder.wasm", "application/wasm", std::string("\0asm", 4)},
           {"/vendor/lib/model.glb", "model/gltf-binary", "glTF"}}) {
    auto r = s.client->Get(e.path, {{"Accept-Encoding", "br, gzip"}});
    ASSERT_TRUE(r) << e.path;
    EXPECT_EQ(r->status, 200) << e.path;
    EXPECT_FALSE(r->has_header("Content-Encoding")) << e.path << ": files are sent as they are";
    EXPECT_EQ(r->get_header_value("Content-Type"), e.type) << e.path;
    EXPECT_EQ(r->body, e.body) << e.path;
  }
  // Routes still answer beside a folder served under "/", and a missing file is the JSON 404.
  auto routed = get("/v1/things/a/parts/b");
  ASSERT_TRUE(routed);
  EXPECT_EQ(routed->status, 200);
  auto missing = get("/pages/none.js");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(nlohmann::json::parse(missing->body)["error"]["code"], "NOT_FOUND");
  // No way out of a folder, whatever the spelling of "..".
  for (const std::string target :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/pages/../../secret.txt",
        "/vendor/lib/../../secret.txt", "/vendor/lib/%2E%2E/%2e%2e/secret.txt",
        "/vendor/lib/..%2f..%2fsecret.txt", "/..\\secret.txt"}) {
    const std::string status = raw_status(s.server->address(), target);
    EXPECT_EQ(status.find(" 200 "), std::string::npos) << target << ": " << status;
    EXPECT_TRUE(status.rfind("HTTP/1.1 4", 0) == 0) << target << ": " << status;
  }
  EXPECT_EQ(raw_status(s.server->address(), "/pages/app.js"), "HTTP/1.1 200 OK");
  // A prefix must be a folder's, and the folder must exist.
  HttpServerSettings no_slash, no_folder;
  no_slash.static_dirs = {{"/web", (root / "web").string()}};
  no_folder.static_dirs = {{"/", (root / "nowhere").string()}};
  EXPECT_FALSE(no_slash.validate().ok());
  EXPECT_FALSE(no_folder.validate().ok());
  fs::remove_all(root);
}

}  // namespace
}  // namespace scanrig::service
