#include "telemetry/metrics_server.h"

#include <httplib.h>
#include <sys/socket.h>

#include <chrono>
#include <thread>

namespace scanrig::telemetry {

struct MetricsServer::Impl {
  httplib::Server http;
  std::thread thread;
  std::string address;
};

StatusOr<std::unique_ptr<MetricsServer>> MetricsServer::start(const std::string& listen,
                                                              MetricsRegistry& registry) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == listen.size()) {
    return absl::InvalidArgumentError("metrics address '" + listen + "' is not host:port");
  }
  std::string host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);  // [::1]:9464
  }
  int port = 0;
  try {
    size_t used = 0;
    port = std::stoi(listen.substr(colon + 1), &used);
    if (used != listen.size() - colon - 1 || port < 0 || port > 65535) throw std::out_of_range("");
  } catch (const std::exception&) {
    return absl::InvalidArgumentError("metrics address '" + listen + "' has no valid port");
  }
  auto impl = std::make_unique<Impl>();
  impl->http.Get("/metrics", [&registry](const httplib::Request&, httplib::Response& response) {
    response.set_content(registry.render(), "text/plain; version=0.0.4; charset=utf-8");
  });
  // cpp-httplib's default sets SO_REUSEPORT, which lets a second process bind the same port
  // and take half the scrapes unnoticed; SO_REUSEADDR alone only lets a restart rebind at once.
  impl->http.set_socket_options([](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // A scrape is one small request: do not keep idle scrapers' connections (and threads) long.
  impl->http.set_keep_alive_timeout(5);
  impl->http.set_read_timeout(5, 0);
  impl->http.set_write_timeout(5, 0);
  const int bound = port == 0 ? impl->http.bind_to_any_port(host)
                              : (impl->http.bind_to_port(host, port) ? port : -1);
  if (bound <= 0) {
    return absl::UnavailableError("cannot listen on " + listen +
                                  " for metrics (address in use or invalid)");
  }
  impl->address = listen.substr(0, colon) + ":" + std::to_string(bound);
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->http.listen_after_bind(); });
  // stop() before the loop runs would be lost (and the destructor's join would wait forever).
  for (int i = 0; i < 2000 && !impl->http.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::unique_ptr<MetricsServer>(new MetricsServer(std::move(impl)));
}

MetricsServer::MetricsServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

MetricsServer::~MetricsServer() {
  impl_->http.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

const std::string& MetricsServer::address() const { return impl_->address; }

}  // namespace scanrig::telemetry
