#pragma once
// Wakes this front end when another one queues a job: the PostgreSQL job store announces every
// job that becomes QUEUED (a submit, a retry, a rescued lease) with NOTIFY on kQueuedChannel in
// the transaction that queues it, and a PgListener LISTENs on its own connection and calls back.
// The front end passes JobQueue::changed_elsewhere, so that a worker long-polling Lease here
// claims a job accepted by another front end at once instead of at its next poll.
//
//   PgListener listener;
//   SCANRIG_RETURN_IF_ERROR(listener.start(
//       config.database, [&](int jobs) { queue.changed_elsewhere(jobs); }, {500, store.origin()}));
//   // ... the destructor (or stop()) ends the thread
//
// `on_change` is told how many jobs were announced since its last call. Each announcement's
// payload names the store that sent it (PgJobStore::origin), and those of `own_origin` are
// not counted: the front end's own queue woke its waiters itself. A lost connection is
// re-established every reconnect_interval_ms, and `on_change(0)` is called after each
// reconnect: notifications sent while it was away are lost (not how many), the jobs are not.
#include <atomic>
#include <functional>
#include <string>
#include <thread>

#include "core/status.h"

namespace scanrig::service {

/// The NOTIFY channel of queued jobs (server/pg_job_store.cpp sends on it).
inline constexpr const char* kQueuedChannel = "scanrig_queued";

struct PgListenerSettings {
  int64_t reconnect_interval_ms = 500;
  std::string own_origin;  ///< announcements with this payload are not counted; "": none
};

class PgListener {
 public:
  PgListener();
  ~PgListener();
  PgListener(const PgListener&) = delete;
  PgListener& operator=(const PgListener&) = delete;

  /// Connects with the libpq connection string, LISTENs and starts the thread; an error if
  /// the first connection fails (later losses are retried).
  Status start(const std::string& conninfo, std::function<void(int)> on_change,
               PgListenerSettings settings = {});
  void stop();
  /// Reconnections after a lost connection (tests).
  int64_t reconnects() const { return reconnects_.load(); }

 private:
  void run();

  std::string conninfo_;
  std::function<void(int)> on_change_;
  PgListenerSettings settings_;
  void* conn_ = nullptr;  // PGconn, kept out of this header
  int wake_fd_ = -1;      // eventfd: stop() interrupts the poll
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> reconnects_{0};
  std::thread thread_;
};

}  // namespace scanrig::service
