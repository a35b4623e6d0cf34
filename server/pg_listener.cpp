#include "server/pg_listener.h"

#include <libpq-fe.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

namespace scanrig::service {
namespace {

PGconn* pg(void* conn) { return static_cast<PGconn*>(conn); }

// A connection that has run LISTEN, or null with `*why` set. TCP keepalives on, so that a
// peer that vanished without closing is noticed on a connection that otherwise only waits.
PGconn* connect_and_listen(const std::string& conninfo, std::string* why) {
  // expand_dbname: `conninfo` may be "key=value ..." or a URI; the later keys add to it.
  const char* keys[] = {"dbname",           "keepalives", "keepalives_idle", "keepalives_interval",
                        "keepalives_count", nullptr};
  const char* values[] = {conninfo.c_str(), "1", "10", "5", "3", nullptr};
  PGconn* c = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  if (c == nullptr || PQstatus(c) != CONNECTION_OK) {
    *why = c ? PQerrorMessage(c) : "out of memory";
    PQfinish(c);
    return nullptr;
  }
  PGresult* r = PQexec(c, (std::string("LISTEN ") + kQueuedChannel).c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  if (!ok) {
    *why = PQerrorMessage(c);
    PQfinish(c);
    return nullptr;
  }
  return c;
}

}  // namespace

PgListener::PgListener() = default;

PgListener::~PgListener() { stop(); }

Status PgListener::start(const std::string& conninfo, std::function<void(int)> on_change,
                         PgListenerSettings settings) {
  if (thread_.joinable()) return absl::FailedPreconditionError("listener already started");
  std::string why;
  PGconn* c = connect_and_listen(conninfo, &why);
  if (c == nullptr) return absl::UnavailableError("LISTEN on the job database: " + why);
  wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    PQfinish(c);
    return absl::InternalError("eventfd for the job database listener");
  }
  conn_ = c;
  conninfo_ = conninfo;
  on_change_ = std::move(on_change);
  settings_ = settings;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return absl::OkStatus();
}

void PgListener::stop() {
  if (!thread_.joinable()) return;
  stop_ = true;
  const uint64_t one = 1;
  (void)!::write(wake_fd_, &one, sizeof one);
  thread_.join();
  PQfinish(pg(conn_));
  conn_ = nullptr;
  close(wake_fd_);
  wake_fd_ = -1;
}

void PgListener::run() {
  while (!stop_) {
    if (conn_ == nullptr) {
      // Lost: wait, unless stopped, and try again.
      pollfd wake{wake_fd_, POLLIN, 0};
      ::poll(&wake, 1, static_cast<int>(settings_.reconnect_interval_ms));
      if (stop_) break;
      std::string why;
      conn_ = connect_and_listen(conninfo_, &why);
      if (conn_ == nullptr) continue;
      ++reconnects_;
      on_change_(0);  // what was queued while away was not announced here
    }
    if (PQstatus(pg(conn_)) != CONNECTION_OK) {
      PQfinish(pg(conn_));
      conn_ = nullptr;
      continue;
    }
    pollfd fds[2] = {{PQsocket(pg(conn_)), POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) continue;  // EINTR
    if (stop_) break;
    if (PQconsumeInput(pg(conn_)) == 0) {  // the server went away
      PQfinish(pg(conn_));
      conn_ = nullptr;
      continue;
    }
    int jobs = 0;
    while (PGnotify* n = PQnotifies(pg(conn_))) {
      if (settings_.own_origin.empty() || settings_.own_origin != n->extra) ++jobs;
      PQfreemem(n);
    }
    if (jobs > 0) on_change_(jobs);
  }
}

}  // namespace scanrig::service
