// MetricsRegistry's text exposition and MetricsServer over real HTTP on 127.0.0.1.
#include <gtest/gtest.h>
#include <httplib.h>

#include <thread>
#include <vector>

#include "telemetry/metrics.h"
#include "telemetry/metrics_server.h"

namespace scanrig::telemetry {
namespace {

TEST(MetricsRegistry, RendersCountersGaugesAndCumulativeHistograms) {
  MetricsRegistry r;
  CounterFamily& c = r.counter("t_requests_total", "Requests\nserved", {"path"});
  GaugeFamily& g = r.gauge("t_depth", "Depth");
  HistogramFamily& h = r.histogram("t_seconds", "Latency", {"m"}, {0.1, 1, 10});
  c.add({"/a\"b\\"});
  c.add({"/a\"b\\"}, 2.5);
  c.add({"/a\"b\\"}, -7);  // a counter never goes down
  g.set({}, 4);
  g.add({}, -1);
  for (double v : {0.05, 0.1, 0.5, 20.0}) h.observe({"x"}, v);
  EXPECT_EQ(r.render(),
            "# HELP t_requests_total Requests\\nserved\n"
            "# TYPE t_requests_total counter\n"
            "t_requests_total{path=\"/a\\\"b\\\\\"} 3.5\n"
            "# HELP t_depth Depth\n"
            "# TYPE t_depth gauge\n"
            "t_depth 3\n"
            "# HELP t_seconds Latency\n"
            "# TYPE t_seconds histogram\n"
            "t_seconds_bucket{m=\"x\",le=\"0.1\"} 2\n"
            "t_seconds_bucket{m=\"x\",le=\"1\"} 3\n"
            "t_seconds_bucket{m=\"x\",le=\"10\"} 3\n"
            "t_seconds_bucket{m=\"x\",le=\"+Inf\"} 4\n"
            "t_seconds_sum{m=\"x\"} 20.65\n"
            "t_seconds_count{m=\"x\"} 4\n")
      << "a value on a bound falls in that bucket (le), buckets are cumulative";
}

TEST(MetricsRegistry, ScrapeRefreshersRunBeforeEachRender) {
  MetricsRegistry r;
  GaugeFamily& g = r.gauge("t_now", "Refreshed");
  int scrapes = 0;
  r.on_scrape([&] { g.set({}, ++scrapes); });
  EXPECT_NE(r.render().find("t_now 1\n"), std::string::npos);
  EXPECT_NE(r.render().find("t_now 2\n"), std::string::npos) << "read again at every scrape";
}

TEST(MetricsRegistry, ConcurrentObservationsAreAllCounted) {
  MetricsRegistry r;
  CounterFamily& c = r.counter("t_total", "Total");
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) c.add({});
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_NE(r.render().find("t_total 40000\n"), std::string::npos);
}

TEST(MetricsServer, ServesMetricsOverHttpAndNothingElse) {
  MetricsRegistry r;
  r.counter("t_hits_total", "Hits").add({}, 7);
  auto server = MetricsServer::start("127.0.0.1:0", r);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string address = (*server)->address();
  const int port = std::stoi(address.substr(address.rfind(':') + 1));
  ASSERT_GT(port, 0) << "port 0 is replaced by the bound one: " << address;
  httplib::Client http("127.0.0.1", port);
  auto ok = http.Get("/metrics");
  ASSERT_TRUE(ok) << "GET /metrics";
  EXPECT_EQ(ok->status, 200);
  EXPECT_EQ(ok->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  EXPECT_NE(ok->body.find("t_hits_total 7\n"), std::string::npos) << ok->body;
  auto missing = http.Get("/");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404) << "only /metrics";

  auto taken = MetricsServer::start(address, r);
  EXPECT_EQ(taken.status().code(), absl::StatusCode::kUnavailable) << "the port is in use";
  server->reset();
  EXPECT_FALSE(http.Get("/metrics")) << "stopped with the object";
}

TEST(MetricsServer, MalformedAddressesAreRefused) {
  MetricsRegistry r;
  for (const char* bad : {"", "9464", "host:", ":9464", "127.0.0.1:x", "127.0.0.1:70000"}) {
    EXPECT_EQ(MetricsServer::start(bad, r).status().code(), absl::StatusCode::kInvalidArgument)
        << "'" << bad << "'";
  }
}

}  // namespace
}  // namespace scanrig::telemetry
