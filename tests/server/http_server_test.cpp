// The HTTP server wrapper on 127.0.0.1: template routes and their parameters, the route table,
// the error model as JSON, CORS from the allow-list.
#include "server/http/http_server.h"

#include <gtest/gtest.h>
#include <httplib.h>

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

}  // namespace
}  // namespace scanrig::service
