#include "support/throwaway_postgres.h"

#include <libpq-fe.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

namespace scanrig::testing {
namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The newest /usr/lib/postgresql/<version>/bin with initdb and pg_ctl; "" if none.
std::string postgres_bin() {
  std::vector<fs::path> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    if (fs::exists(e.path() / "bin" / "initdb") && fs::exists(e.path() / "bin" / "pg_ctl")) {
      found.push_back(e.path() / "bin");
    }
  }
  if (found.empty()) return "";
  std::sort(found.begin(), found.end(), [](const fs::path& a, const fs::path& b) {
    return std::stoi(a.parent_path().filename().string()) <
           std::stoi(b.parent_path().filename().string());
  });
  return found.back().string();
}

std::string random_suffix() {
  std::random_device rd;
  std::ostringstream s;
  s << std::hex << rd() << rd();
  return s.str();
}

}  // namespace

ThrowawayPostgres& ThrowawayPostgres::shared() {
  static ThrowawayPostgres server;
  return server;
}

ThrowawayPostgres::ThrowawayPostgres() {
  bin_ = postgres_bin();
  if (bin_.empty()) {
    why_ =
        "PostgreSQL is not installed (/usr/lib/postgresql/*/bin/initdb; "
        "deploy/install-deps.sh installs postgresql-15)";
    return;
  }
  as_root_ = geteuid() == 0;
  // Short and outside /root: the socket path must stay under 108 bytes and the postgres user
  // must reach it.
  char templ[] = "/tmp/pg.XXXXXX";
  if (mkdtemp(templ) == nullptr) {
    why_ = "cannot create a folder for PostgreSQL under /tmp";
    return;
  }
  dir_ = templ;
  chmod(dir_.c_str(), 0755);
  if (as_root_ && std::system(("chown postgres: '" + dir_ + "'").c_str()) != 0) {
    why_ = "cannot give " + dir_ + " to the postgres user";
    return;
  }
  port_ = 20000 + static_cast<int>(getpid() % 40000);  // names the socket file only
  const std::string init = as_postgres(
      "'" + bin_ + "/initdb' -D '" + dir_ +
      "/data' -U test --auth=trust -E UTF8 --locale=C --no-sync > '" + dir_ + "/initdb.log' 2>&1");
  if (std::system(init.c_str()) != 0) {
    why_ = "initdb failed: " + slurp(dir_ + "/initdb.log");
    return;
  }
  if (!start()) why_ = "PostgreSQL did not start: " + slurp(dir_ + "/server.log");
}

ThrowawayPostgres::~ThrowawayPostgres() {
  if (!dir_.empty()) {
    stop("immediate");
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

std::string ThrowawayPostgres::as_postgres(const std::string& command) const {
  // cd /: runuser keeps the working directory, which the postgres user may not enter.
  if (!as_root_) return command;
  std::string quoted;
  for (char c : command) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted.push_back(c);
    }
  }
  return "cd / && runuser -u postgres -- sh -c '" + quoted + "'";
}

bool ThrowawayPostgres::start() {
  const std::string cmd =
      as_postgres("'" + bin_ + "/pg_ctl' -D '" + dir_ + "/data' -l '" + dir_ +
                  "/server.log' -w -t 60 -s -o \"-k " + dir_ + " -p " + std::to_string(port_) +
                  " -c listen_addresses= -c fsync=" + (fsync_ ? "on" : "off") +
                  " -c full_page_writes=" + (fsync_ ? "on" : "off") +
                  "\" "
                  "start > /dev/null 2>&1");
  return std::system(cmd.c_str()) == 0;
}

bool ThrowawayPostgres::stop(const std::string& mode) {
  const std::string cmd = as_postgres("'" + bin_ + "/pg_ctl' -D '" + dir_ + "/data' -m " + mode +
                                      " -w -s stop > /dev/null 2>&1");
  return std::system(cmd.c_str()) == 0;
}

bool ThrowawayPostgres::set_fsync(bool on) {
  if (on == fsync_) return true;
  if (!stop("fast")) return false;
  fsync_ = on;
  return start();
}

std::string ThrowawayPostgres::conninfo(const std::string& database) const {
  return "host=" + dir_ + " port=" + std::to_string(port_) + " user=test dbname=" + database +
         " connect_timeout=5";
}

std::string ThrowawayPostgres::create_database() {
  if (!ok()) return "";
  const std::string name = "t_" + random_suffix();
  PGconn* c = PQconnectdb(conninfo("postgres").c_str());
  bool made = false;
  if (PQstatus(c) == CONNECTION_OK) {
    PGresult* r = PQexec(c, ("CREATE DATABASE " + name).c_str());
    made = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
  }
  PQfinish(c);
  return made ? name : "";
}

}  // namespace scanrig::testing
