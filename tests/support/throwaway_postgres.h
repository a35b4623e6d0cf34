#pragma once
// A real PostgreSQL server for one test process: initdb and pg_ctl from Debian's postgresql-15
// in a temporary folder (as the `postgres` user when the tests run as root: initdb refuses
// root), listening only on a Unix socket in that folder. fsync is off (a test survives the server
// process crashing, not the machine) but commits wait for the WAL write, so an acknowledged
// commit survives `pg_ctl stop -m immediate`. Stopped and removed with
// the object.
//
//   ThrowawayPostgres& pg = ThrowawayPostgres::shared();
//   if (!pg.ok()) GTEST_SKIP() << pg.why();         // no PostgreSQL binaries on this machine
//   std::string db = pg.create_database();           // a fresh, empty database
//   PgJobStore store;  store.open(pg.conninfo(db));
//   pg.stop("immediate"); pg.start();                // a crash and a restart
#include <string>

namespace scanrig::testing {

class ThrowawayPostgres {
 public:
  /// One server per test process, started on first use.
  static ThrowawayPostgres& shared();
  ~ThrowawayPostgres();

  bool ok() const { return why_.empty(); }
  /// Why the server is not running (binaries missing, initdb or start failed, with its log).
  const std::string& why() const { return why_; }
  /// A libpq connection string for `database` on this server.
  std::string conninfo(const std::string& database) const;
  /// Creates an empty database with a fresh name and returns the name ("" on failure).
  std::string create_database();
  /// pg_ctl stop with `mode` (smart, fast, immediate); true if it stopped.
  bool stop(const std::string& mode = "fast");
  /// pg_ctl start (waits until it accepts connections); true if it started.
  bool start();
  /// Restarts the server with fsync (and full_page_writes) on or off: off by default, on
  /// for a benchmark whose commits must reach the disk as in production.
  bool set_fsync(bool on);

 private:
  ThrowawayPostgres();
  std::string as_postgres(const std::string& command) const;
  std::string bin_, dir_, why_;
  int port_ = 0;
  bool as_root_ = false;
  bool fsync_ = false;
};

}  // namespace scanrig::testing
