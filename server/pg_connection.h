#pragma once
// One libpq connection for the PostgreSQL stores (server/pg_job_store.h, server/pg_blob_store.h):
// statements with parameters, transactions, the mapping of server errors onto the one error
// model, and a reconnect on the next call after the connection was lost.
//
//   PgConnection db("host=db.internal dbname=scanrig");
//   SCANRIG_ASSIGN_OR_RETURN(PgResult r, db.exec("SELECT size FROM blobs WHERE digest = $1", {d}));
//   Status s = db.txn([&]() -> Status { ...db.exec(...)... });
//
// A PgConnection is not thread-safe; PgPool hands connections to threads one at a time.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/status.h"

typedef struct pg_conn PGconn;      // libpq-fe.h, kept out of this header
typedef struct pg_result PGresult;  // libpq-fe.h

namespace scanrig::service {

using PgParam = std::optional<std::string>;  ///< nullopt: SQL NULL

std::string pg_num(int64_t v);
std::string pg_num(double v);  ///< round-trips exactly

/// A PGresult, cleared on scope exit.
class PgResult {
 public:
  explicit PgResult(PGresult* r = nullptr) : r_(r) {}
  PgResult(PgResult&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  PgResult& operator=(PgResult&& o) noexcept;
  PgResult(const PgResult&) = delete;
  PgResult& operator=(const PgResult&) = delete;
  ~PgResult();

  int rows() const;
  bool null(int row, int col) const;
  std::string text(int row, int col) const;  ///< the value's bytes (text or binary)
  int64_t i64(int row, int col) const;       ///< of a text-format result
  double f64(int row, int col) const;        ///< of a text-format result
  int64_t affected() const;                  ///< rows an INSERT/UPDATE/DELETE touched
  PGresult* raw() const { return r_; }

 private:
  PGresult* r_;
};

/// One statement of PgConnection::exec_together.
struct PgStatement {
  const std::string& sql;
  const std::vector<PgParam>& params;
};

struct PgExecOptions {
  int binary_param = -1;       ///< index of a parameter sent as raw bytes (BYTEA), -1: none
  bool binary_result = false;  ///< every result column as raw bytes (a BYTEA's contents)
};

class PgConnection {
 public:
  /// `session_setup`: statements run after every (re)connect (session settings).
  explicit PgConnection(std::string conninfo, std::vector<std::string> session_setup = {});
  ~PgConnection();
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  /// Connects (or reconnects after a loss): UNAVAILABLE when the server cannot be reached.
  Status connect();
  /// One statement; without parameters several (the simple protocol: migration steps).
  /// A statement with parameters is prepared on its first use on this connection and
  /// executed by name afterwards: the server parses it once per session, and after a few
  /// executions plans it once (its generic plan) instead of on every call.
  /// A unique violation is AlreadyExists; a lost connection, a shutdown, a serialization
  /// failure or a deadlock UNAVAILABLE (the caller may retry); anything else INTERNAL.
  StatusOr<PgResult> exec(const std::string& sql, const std::vector<PgParam>& params = {},
                          const PgExecOptions& options = {});

  /// Several statements sent at once and answered at once (libpq's pipeline mode): one
  /// round trip, e.g. BEGIN with a transaction's first statement, or its last with COMMIT.
  /// Each runs as exec() runs one with parameters; after an error the rest are not run and
  /// the first error is returned (an open transaction is then aborted: roll it back).
  StatusOr<std::vector<PgResult>> exec_together(const std::vector<PgStatement>& statements);

  /// Runs `body` in BEGIN ... COMMIT, rolled back on any error.
  template <typename F>
  auto txn(F&& body) -> decltype(body()) {
    SCANRIG_RETURN_IF_ERROR(exec("BEGIN").status());
    auto result = body();
    if (!result.ok()) {
      (void)exec("ROLLBACK");
      return result;
    }
    if (auto c = exec("COMMIT"); !c.ok()) {
      (void)exec("ROLLBACK");
      return c.status();
    }
    return result;
  }

  bool is_open() const { return conn_ != nullptr; }
  /// A transaction is open on the session (ROLLBACK ends it).
  bool in_transaction() const;

 private:
  Status error_of(PGresult* r, const std::string& sql);

  /// The name `sql` is prepared under on this session, preparing it first; "" when the
  /// session holds kMaxPrepared statements already (then it is sent unprepared).
  StatusOr<std::string> prepared_name(const std::string& sql, int params);

  static constexpr size_t kMaxPrepared = 128;

  std::string conninfo_;
  std::vector<std::string> setup_;
  std::unordered_map<std::string, std::string> prepared_;  // sql -> name, this session's
  PGconn* conn_ = nullptr;
  bool broken_ = false;  // a call failed without a server error: reconnect before the next
};

/// Connections to one database, opened as needed up to a cap; a caller past the cap waits for
/// one to be given back. Each connection runs `session_setup` after every (re)connect.
/// Thread-safe.
class PgPool {
 public:
  PgPool(std::string conninfo, int max_connections, std::vector<std::string> session_setup = {});
  ~PgPool();
  PgPool(const PgPool&) = delete;
  PgPool& operator=(const PgPool&) = delete;

  /// A connection held until the handle goes.
  class Handle {
   public:
    Handle(PgPool* pool, std::unique_ptr<PgConnection> c) : pool_(pool), c_(std::move(c)) {}
    Handle(Handle&& o) noexcept = default;
    Handle& operator=(Handle&&) = delete;
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    ~Handle();
    PgConnection* operator->() { return c_.get(); }
    PgConnection& operator*() { return *c_; }

   private:
    PgPool* pool_;
    std::unique_ptr<PgConnection> c_;
  };

  Handle take();

 private:
  void give_back(std::unique_ptr<PgConnection> c);

  std::string conninfo_;
  int cap_;
  std::vector<std::string> setup_;
  int open_ = 0;
  std::vector<std::unique_ptr<PgConnection>> idle_;
  std::mutex mutex_;
  std::condition_variable free_;
};

/// Brings the database's schema (the tables of every PostgreSQL store, one version) to this
/// build's, forward only, under a transaction-scoped advisory lock: two front ends starting
/// together apply each step once. FailedPrecondition if the database is newer than this build.
Status pg_migrate(PgConnection& db);
/// The schema version the database is at.
StatusOr<int> pg_schema_version(PgConnection& db);

}  // namespace scanrig::service
