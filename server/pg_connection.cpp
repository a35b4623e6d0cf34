#include "server/pg_connection.h"

#include <libpq-fe.h>

#include <cstdio>
#include <cstdlib>

namespace scanrig::service {
namespace {

// Each entry brings the schema from its index to its index + 1; entries are never edited once
// released, only appended (forward-only). Applied at open under the advisory lock below.
const std::vector<const char*> kMigrations = {
    // 0 -> 1: the jobs, their attempts' artifacts and their transitions log.
    R"sql(
CREATE TABLE jobs (
  seq BIGSERIAL PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  tenant TEXT NOT NULL,
  idem_key TEXT,
  request_digest TEXT NOT NULL,
  state INTEGER NOT NULL,
  template TEXT NOT NULL,
  settings TEXT NOT NULL,
  landmarks TEXT NOT NULL,
  scan_digest TEXT NOT NULL,
  scan_size BIGINT NOT NULL,
  attempt INTEGER NOT NULL,
  max_attempts INTEGER NOT NULL,
  lease_token TEXT NOT NULL,
  lease_worker TEXT NOT NULL,
  lease_expires_ms BIGINT NOT NULL,
  not_before_ms BIGINT NOT NULL,
  stage TEXT NOT NULL,
  fraction DOUBLE PRECISION NOT NULL,
  progress_message TEXT NOT NULL,
  progress_ms BIGINT NOT NULL,
  error_code TEXT NOT NULL,
  error_message TEXT NOT NULL,
  error_retryable INTEGER NOT NULL,
  artifacts_json TEXT NOT NULL,
  levels_json TEXT NOT NULL,
  created_ms BIGINT NOT NULL,
  updated_ms BIGINT NOT NULL,
  finished_ms BIGINT NOT NULL,
  files_deleted_ms BIGINT NOT NULL DEFAULT 0);
CREATE UNIQUE INDEX jobs_idem ON jobs (tenant, idem_key) WHERE idem_key IS NOT NULL;
CREATE INDEX jobs_queued ON jobs (seq) WHERE state = 1;
CREATE INDEX jobs_running ON jobs (lease_expires_ms) WHERE state = 2;
CREATE INDEX jobs_tenant ON jobs (tenant, seq);
CREATE INDEX jobs_finished ON jobs (finished_ms, seq) WHERE finished_ms > 0;
CREATE TABLE attempt_artifacts (
  job_id TEXT NOT NULL,
  attempt INTEGER NOT NULL,
  name TEXT NOT NULL,
  size BIGINT NOT NULL,
  digest TEXT NOT NULL,
  PRIMARY KEY (job_id, attempt, name));
CREATE TABLE transitions (
  id BIGSERIAL PRIMARY KEY,
  job_id TEXT NOT NULL,
  attempt INTEGER NOT NULL,
  from_state INTEGER NOT NULL,
  to_state INTEGER NOT NULL,
  at_ms BIGINT NOT NULL,
  reason TEXT NOT NULL);
CREATE INDEX transitions_job ON transitions (job_id, id);
)sql",
    // 1 -> 2: blobs (server/pg_blob_store.h). A blob is the list of its chunks; a chunk (at
    // most 1 MiB) is stored once under its own SHA-256, whichever blobs hold it. Chunks are
    // not compressed (scans are Draco already) and live out of line.
    R"sql(
CREATE TABLE blob_chunk_data (
  digest TEXT PRIMARY KEY,
  size INTEGER NOT NULL,
  data BYTEA NOT NULL,
  touched_ms BIGINT NOT NULL);
ALTER TABLE blob_chunk_data ALTER COLUMN data SET STORAGE EXTERNAL;
CREATE TABLE blobs (
  digest TEXT PRIMARY KEY,
  size BIGINT NOT NULL,
  chunk_bytes INTEGER NOT NULL,
  touched_ms BIGINT NOT NULL);
CREATE TABLE blob_chunks (
  blob TEXT NOT NULL,
  idx INTEGER NOT NULL,
  chunk TEXT NOT NULL,
  PRIMARY KEY (blob, idx));
CREATE INDEX blob_chunks_chunk ON blob_chunks (chunk);
)sql",
};

// pg_advisory_xact_lock key of the migration step ("scanrig" in ASCII, as a number).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(32199700764985703)";

}  // namespace

std::string pg_num(int64_t v) { return std::to_string(v); }

std::string pg_num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

PgResult& PgResult::operator=(PgResult&& o) noexcept {
  std::swap(r_, o.r_);
  return *this;
}

PgResult::~PgResult() { PQclear(r_); }

int PgResult::rows() const { return PQntuples(r_); }

bool PgResult::null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }

std::string PgResult::text(int row, int col) const {
  return std::string(PQgetvalue(r_, row, col), static_cast<size_t>(PQgetlength(r_, row, col)));
}

int64_t PgResult::i64(int row, int col) const {
  return std::strtoll(PQgetvalue(r_, row, col), nullptr, 10);
}

double PgResult::f64(int row, int col) const {
  return std::strtod(PQgetvalue(r_, row, col), nullptr);
}

int64_t PgResult::affected() const { return std::strtoll(PQcmdTuples(r_), nullptr, 10); }

PgConnection::PgConnection(std::string conninfo, std::vector<std::string> session_setup)
    : conninfo_(std::move(conninfo)), setup_(std::move(session_setup)) {}

PgConnection::~PgConnection() {
  if (conn_) PQfinish(conn_);
}

Status PgConnection::connect() {
  bool fresh = false;
  if (conn_ == nullptr) {
    conn_ = PQconnectdb(conninfo_.c_str());
    fresh = true;
  } else if (broken_ || PQstatus(conn_) != CONNECTION_OK) {
    PQreset(conn_);
    fresh = true;
  }
  broken_ = false;
  if (conn_ == nullptr || PQstatus(conn_) != CONNECTION_OK) {
    return absl::UnavailableError(std::string("PostgreSQL unreachable: ") +
                                  (conn_ ? PQerrorMessage(conn_) : "out of memory"));
  }
  // A reset connection is a new session: its settings are made again, its statements
  // prepared again.
  if (fresh) prepared_.clear();
  for (size_t i = 0; fresh && i < setup_.size(); ++i) {
    PgResult r(PQexec(conn_, setup_[i].c_str()));
    if (PQresultStatus(r.raw()) != PGRES_COMMAND_OK) return error_of(r.raw(), setup_[i]);
  }
  return absl::OkStatus();
}

// By SQLSTATE: a unique violation is AlreadyExists; a lost connection, a shutdown or a
// serialization conflict UNAVAILABLE (the caller may retry).
Status PgConnection::error_of(PGresult* r, const std::string& sql) {
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string code = state ? state : "";
  const std::string msg =
      "postgres: " + std::string(PQerrorMessage(conn_)) + " in: " + sql.substr(0, 60);
  if (code == "23505") return absl::AlreadyExistsError(msg);
  // No SQLSTATE: the error is the client's own (a lost connection, a dead server).
  if (code.empty() || PQstatus(conn_) != CONNECTION_OK) broken_ = true;
  if (broken_ || code.rfind("08", 0) == 0 || code.rfind("57", 0) == 0 || code == "40001" ||
      code == "40P01") {
    return absl::UnavailableError(msg);
  }
  return absl::InternalError(msg);
}

namespace {

// A statement's parameters as libpq takes them.
struct ParamArrays {
  ParamArrays(const std::vector<PgParam>& params, int binary_param)
      : values(params.size()), lengths(params.size(), 0), formats(params.size(), 0) {
    for (size_t i = 0; i < params.size(); ++i) {
      values[i] = params[i] ? params[i]->c_str() : nullptr;
      if (static_cast<int>(i) == binary_param && params[i]) {
        lengths[i] = static_cast<int>(params[i]->size());
        formats[i] = 1;
      }
    }
  }
  int size() const { return static_cast<int>(values.size()); }

  std::vector<const char*> values;
  std::vector<int> lengths, formats;
};

bool succeeded(const PgResult& r) {
  // A null result (out of memory, a lost connection) has the status PGRES_FATAL_ERROR.
  const ExecStatusType status = PQresultStatus(r.raw());
  return status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
}

}  // namespace

StatusOr<PgResult> PgConnection::exec(const std::string& sql, const std::vector<PgParam>& params,
                                      const PgExecOptions& options) {
  SCANRIG_RETURN_IF_ERROR(connect());
  const ParamArrays p(params, options.binary_param);
  // Without parameters, the simple protocol: a migration step is several statements.
  if (p.size() == 0 && !options.binary_result) {
    PgResult r(PQexec(conn_, sql.c_str()));
    if (!succeeded(r)) return error_of(r.raw(), sql);
    return r;
  }
  SCANRIG_ASSIGN_OR_RETURN(const std::string name, prepared_name(sql, p.size()));
  const int result_format = options.binary_result ? 1 : 0;
  PgResult r(name.empty() ? PQexecParams(conn_, sql.c_str(), p.size(), nullptr, p.values.data(),
                                         p.lengths.data(), p.formats.data(), result_format)
                          : PQexecPrepared(conn_, name.c_str(), p.size(), p.values.data(),
                                           p.lengths.data(), p.formats.data(), result_format));
  if (!succeeded(r)) return error_of(r.raw(), sql);
  return r;
}

StatusOr<std::vector<PgResult>> PgConnection::exec_together(
    const std::vector<PgStatement>& statements) {
  SCANRIG_RETURN_IF_ERROR(connect());
  // Prepared before the pipeline: PQprepare waits for its answer, which pipeline mode forbids.
  std::vector<std::string> names;
  for (const PgStatement& st : statements) {
    std::string name;
    if (!st.params.empty()) {
      SCANRIG_ASSIGN_OR_RETURN(name, prepared_name(st.sql, static_cast<int>(st.params.size())));
    }
    names.push_back(std::move(name));
  }
  auto lost = [&](const char* what) {
    broken_ = true;  // whatever state the pipeline is in, the next call starts a new session
    return absl::UnavailableError(std::string("postgres: ") + what + ": " + PQerrorMessage(conn_));
  };
  if (PQenterPipelineMode(conn_) != 1) return lost("cannot enter pipeline mode");
  for (size_t i = 0; i < statements.size(); ++i) {
    const ParamArrays p(statements[i].params, -1);
    const int sent = names[i].empty()
                         ? PQsendQueryParams(conn_, statements[i].sql.c_str(), p.size(), nullptr,
                                             p.values.data(), p.lengths.data(), p.formats.data(), 0)
                         : PQsendQueryPrepared(conn_, names[i].c_str(), p.size(), p.values.data(),
                                               p.lengths.data(), p.formats.data(), 0);
    if (sent != 1) return lost("sending a pipelined statement");
  }
  if (PQpipelineSync(conn_) != 1) return lost("sending a pipeline");
  // Each statement's result and a null after it, then the sync's. After an error the later
  // statements are not run (PGRES_PIPELINE_ABORTED); the first error is the answer.
  std::vector<PgResult> results;
  Status first_error;
  for (const PgStatement& st : statements) {
    PgResult r(PQgetResult(conn_));
    if (r.raw() == nullptr) return lost("the pipeline's answer ended early");
    if (first_error.ok() && !succeeded(r)) first_error = error_of(r.raw(), st.sql);
    results.push_back(std::move(r));
    if (PQgetResult(conn_) != nullptr) return lost("more than one result for a statement");
  }
  PgResult sync(PQgetResult(conn_));
  if (PQresultStatus(sync.raw()) != PGRES_PIPELINE_SYNC) return lost("no end of the pipeline");
  if (PQexitPipelineMode(conn_) != 1) return lost("cannot leave pipeline mode");
  if (!first_error.ok()) return first_error;
  return results;
}

bool PgConnection::in_transaction() const {
  if (conn_ == nullptr) return false;
  const PGTransactionStatusType t = PQtransactionStatus(conn_);
  return t == PQTRANS_INTRANS || t == PQTRANS_INERROR;
}

StatusOr<std::string> PgConnection::prepared_name(const std::string& sql, int params) {
  if (auto it = prepared_.find(sql); it != prepared_.end()) return it->second;
  if (prepared_.size() >= kMaxPrepared) return std::string();
  std::string name = "scanrig_" + std::to_string(prepared_.size());
  // Parameter types are inferred from the statement, as PQexecParams does.
  PgResult r(PQprepare(conn_, name.c_str(), sql.c_str(), params, nullptr));
  if (PQresultStatus(r.raw()) != PGRES_COMMAND_OK) return error_of(r.raw(), sql);
  prepared_.emplace(sql, name);
  return name;
}

PgPool::PgPool(std::string conninfo, int max_connections, std::vector<std::string> session_setup)
    : conninfo_(std::move(conninfo)), cap_(max_connections), setup_(std::move(session_setup)) {}

PgPool::~PgPool() = default;

PgPool::Handle::~Handle() {
  if (c_) pool_->give_back(std::move(c_));
}

PgPool::Handle PgPool::take() {
  std::unique_lock lock(mutex_);
  free_.wait(lock, [&] { return !idle_.empty() || open_ < cap_; });
  if (!idle_.empty()) {
    std::unique_ptr<PgConnection> c = std::move(idle_.back());
    idle_.pop_back();
    return Handle(this, std::move(c));
  }
  ++open_;
  return Handle(this, std::make_unique<PgConnection>(conninfo_, setup_));
}

void PgPool::give_back(std::unique_ptr<PgConnection> c) {
  {
    std::lock_guard lock(mutex_);
    idle_.push_back(std::move(c));
  }
  free_.notify_one();
}

Status pg_migrate(PgConnection& db) {
  SCANRIG_RETURN_IF_ERROR(db.exec("SET client_min_messages = warning").status());
  return db.txn([&]() -> Status {
    // The lock first: it serializes front ends starting at once, even the table's creation.
    SCANRIG_RETURN_IF_ERROR(db.exec(kMigrationLock).status());
    SCANRIG_RETURN_IF_ERROR(
        db.exec("CREATE TABLE IF NOT EXISTS scanrig_schema (version INTEGER NOT NULL)").status());
    SCANRIG_ASSIGN_OR_RETURN(PgResult v, db.exec("SELECT version FROM scanrig_schema"));
    int version = 0;
    if (v.rows() == 0) {
      SCANRIG_RETURN_IF_ERROR(db.exec("INSERT INTO scanrig_schema VALUES (0)").status());
    } else {
      version = static_cast<int>(v.i64(0, 0));
    }
    const int latest = static_cast<int>(kMigrations.size());
    if (version > latest) {
      return absl::FailedPreconditionError("the job database has schema version " +
                                           std::to_string(version) + ", newer than this build (" +
                                           std::to_string(latest) + ")");
    }
    for (int step = version; step < latest; ++step) {
      SCANRIG_RETURN_IF_ERROR(db.exec(kMigrations[static_cast<size_t>(step)]).status());
    }
    return db.exec("UPDATE scanrig_schema SET version = $1", {pg_num(int64_t{latest})}).status();
  });
}

StatusOr<int> pg_schema_version(PgConnection& db) {
  SCANRIG_ASSIGN_OR_RETURN(PgResult v, db.exec("SELECT version FROM scanrig_schema"));
  if (v.rows() == 0) return 0;
  return static_cast<int>(v.i64(0, 0));
}

}  // namespace scanrig::service
