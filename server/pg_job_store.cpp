#include "server/pg_job_store.h"

#include <libpq-fe.h>

#include <cstdio>
#include <cstdlib>
#include <optional>

#include "server/job_record_json.h"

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
};

// pg_advisory_xact_lock key of the migration step ("scanrig" in ASCII, as a number).
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(32199700764985703)";

constexpr const char* kPgColumns =
    "seq, id, tenant, idem_key, request_digest, state, template, settings, landmarks, "
    "scan_digest, scan_size, attempt, max_attempts, lease_token, lease_worker, "
    "lease_expires_ms, not_before_ms, stage, fraction, progress_message, progress_ms, "
    "error_code, error_message, error_retryable, artifacts_json, levels_json, created_ms, "
    "updated_ms, finished_ms, files_deleted_ms";

constexpr const char* kPgInsertSql =
    "INSERT INTO jobs(id, tenant, idem_key, request_digest, state, template, settings, "
    "landmarks, scan_digest, scan_size, attempt, max_attempts, lease_token, lease_worker, "
    "lease_expires_ms, not_before_ms, stage, fraction, progress_message, progress_ms, "
    "error_code, error_message, error_retryable, artifacts_json, levels_json, created_ms, "
    "updated_ms, finished_ms, files_deleted_ms) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, "
    "$11, $12, $13, $14, $15, $16, $17, $18, $19, $20, $21, $22, $23, $24, $25, $26, $27, $28, "
    "$29)";

constexpr const char* kPgUpdateSql =
    "UPDATE jobs SET tenant = $2, idem_key = $3, request_digest = $4, state = $5, template = $6, "
    "settings = $7, landmarks = $8, scan_digest = $9, scan_size = $10, attempt = $11, "
    "max_attempts = $12, lease_token = $13, lease_worker = $14, lease_expires_ms = $15, "
    "not_before_ms = $16, stage = $17, fraction = $18, progress_message = $19, "
    "progress_ms = $20, error_code = $21, error_message = $22, error_retryable = $23, "
    "artifacts_json = $24, levels_json = $25, created_ms = $26, updated_ms = $27, "
    "finished_ms = $28, files_deleted_ms = $29 WHERE id = $1";

// The blobs a job keeps, as in the SQLite store: its scan, and its current attempt's artifacts.
constexpr const char* kPgKeptBlobsSql =
    "SELECT scan_digest AS digest, scan_size AS size FROM jobs WHERE files_deleted_ms = 0 AND "
    "($1 = '' OR tenant = $1) "
    "UNION ALL SELECT a.digest, a.size FROM attempt_artifacts a JOIN jobs j ON a.job_id = j.id "
    "AND a.attempt = j.attempt WHERE j.files_deleted_ms = 0 AND ($1 = '' OR j.tenant = $1)";

using Param = std::optional<std::string>;  // nullopt: SQL NULL

std::string num(int64_t v) { return std::to_string(v); }

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);  // round-trips exactly
  return buf;
}

// A PGresult, cleared on scope exit.
class Result {
 public:
  explicit Result(PGresult* r = nullptr) : r_(r) {}
  Result(Result&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  Result& operator=(Result&& o) noexcept {
    std::swap(r_, o.r_);
    return *this;
  }
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  ~Result() { PQclear(r_); }

  int rows() const { return PQntuples(r_); }
  bool null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }
  std::string text(int row, int col) const {
    return std::string(PQgetvalue(r_, row, col), static_cast<size_t>(PQgetlength(r_, row, col)));
  }
  int64_t i64(int row, int col) const {
    return std::strtoll(PQgetvalue(r_, row, col), nullptr, 10);
  }
  double f64(int row, int col) const { return std::strtod(PQgetvalue(r_, row, col), nullptr); }
  int64_t affected() const { return std::strtoll(PQcmdTuples(r_), nullptr, 10); }
  PGresult* raw() const { return r_; }

 private:
  PGresult* r_;
};

JobRecord read_row(const Result& r, int row) {
  JobRecord j;
  int c = 0;
  j.seq = r.i64(row, c++);
  j.id = JobId(r.text(row, c++));
  j.tenant = TenantId(r.text(row, c++));
  j.idempotency_key = r.null(row, c) ? std::string() : r.text(row, c);
  ++c;
  j.request_digest = r.text(row, c++);
  j.state = static_cast<JobState>(r.i64(row, c++));
  j.template_name = r.text(row, c++);
  j.settings_json = r.text(row, c++);
  j.landmarks_json = r.text(row, c++);
  j.scan_digest = BlobDigest(r.text(row, c++));
  j.scan_size = r.i64(row, c++);
  j.attempt = static_cast<int>(r.i64(row, c++));
  j.max_attempts = static_cast<int>(r.i64(row, c++));
  j.lease_token = LeaseToken(r.text(row, c++));
  j.lease_worker = WorkerId(r.text(row, c++));
  j.lease_expires_ms = r.i64(row, c++);
  j.not_before_ms = r.i64(row, c++);
  j.stage = r.text(row, c++);
  j.fraction = r.f64(row, c++);
  j.progress_message = r.text(row, c++);
  j.progress_ms = r.i64(row, c++);
  j.error_code = r.text(row, c++);
  j.error_message = r.text(row, c++);
  j.error_retryable = r.i64(row, c++) != 0;
  j.artifacts = artifacts_from_json(r.text(row, c++));
  j.levels = levels_from_json(r.text(row, c++));
  j.created_ms = r.i64(row, c++);
  j.updated_ms = r.i64(row, c++);
  j.finished_ms = r.i64(row, c++);
  j.files_deleted_ms = r.i64(row, c++);
  return j;
}

std::vector<JobRecord> read_rows(const Result& r) {
  std::vector<JobRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_row(r, i));
  return out;
}

// Every column but seq, as $1 (id) .. $29 (files_deleted_ms).
std::vector<Param> row_params(const JobRecord& j) {
  return {j.id.value(),
          j.tenant.value(),
          j.idempotency_key.empty() ? Param() : Param(j.idempotency_key),
          j.request_digest,
          num(static_cast<int64_t>(j.state)),
          j.template_name,
          j.settings_json,
          j.landmarks_json,
          j.scan_digest.value(),
          num(j.scan_size),
          num(static_cast<int64_t>(j.attempt)),
          num(static_cast<int64_t>(j.max_attempts)),
          j.lease_token.value(),
          j.lease_worker.value(),
          num(j.lease_expires_ms),
          num(j.not_before_ms),
          j.stage,
          num(j.fraction),
          j.progress_message,
          num(j.progress_ms),
          j.error_code,
          j.error_message,
          num(static_cast<int64_t>(j.error_retryable ? 1 : 0)),
          artifacts_to_json(j.artifacts),
          levels_to_json(j.levels),
          num(j.created_ms),
          num(j.updated_ms),
          num(j.finished_ms),
          num(j.files_deleted_ms)};
}

}  // namespace

struct PgJobStore::Impl {
  std::string conninfo;
  PGconn* conn = nullptr;
  bool broken = false;  // a call failed without a server error: reconnect before the next

  ~Impl() {
    if (conn) PQfinish(conn);
  }

  // A connection that works, re-established if it was lost.
  Status connected() {
    if (conn == nullptr) {
      conn = PQconnectdb(conninfo.c_str());
    } else if (broken || PQstatus(conn) != CONNECTION_OK) {
      PQreset(conn);
    }
    broken = false;
    if (conn == nullptr || PQstatus(conn) != CONNECTION_OK) {
      return absl::UnavailableError(std::string("job database unreachable: ") +
                                    (conn ? PQerrorMessage(conn) : "out of memory"));
    }
    return absl::OkStatus();
  }

  // The error of a failed statement, by SQLSTATE: a unique violation is AlreadyExists, a lost
  // connection, a shutdown or a serialization conflict UNAVAILABLE (the caller may retry).
  Status error_of(PGresult* r, const std::string& sql) {
    const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
    const std::string code = state ? state : "";
    const std::string msg =
        "postgres: " + std::string(PQerrorMessage(conn)) + " in: " + sql.substr(0, 60);
    if (code == "23505") return absl::AlreadyExistsError(msg);
    // No SQLSTATE: the error is the client's own (a lost connection, a dead server).
    if (code.empty() || PQstatus(conn) != CONNECTION_OK) broken = true;
    if (broken || code.rfind("08", 0) == 0 || code.rfind("57", 0) == 0 || code == "40001" ||
        code == "40P01") {
      return absl::UnavailableError(msg);
    }
    return absl::InternalError(msg);
  }

  StatusOr<Result> exec(const std::string& sql, const std::vector<Param>& params = {}) {
    SCANRIG_RETURN_IF_ERROR(connected());
    std::vector<const char*> values;
    for (const Param& p : params) values.push_back(p ? p->c_str() : nullptr);
    // Without parameters, the simple protocol: a migration step is several statements.
    Result r(params.empty() ? PQexec(conn, sql.c_str())
                            : PQexecParams(conn, sql.c_str(), static_cast<int>(values.size()),
                                           nullptr, values.data(), nullptr, nullptr, 0));
    // A null result (out of memory, a lost connection) has the status PGRES_FATAL_ERROR.
    const ExecStatusType status = PQresultStatus(r.raw());
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) return error_of(r.raw(), sql);
    return r;
  }

  // Runs `body` in BEGIN ... COMMIT, rolled back on any error.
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

  StatusOr<std::optional<JobRecord>> select_one(const std::string& where,
                                                const std::vector<Param>& params) {
    SCANRIG_ASSIGN_OR_RETURN(
        Result r, exec(std::string("SELECT ") + kPgColumns + " FROM jobs WHERE " + where, params));
    if (r.rows() == 0) return std::optional<JobRecord>();
    return std::optional<JobRecord>(read_row(r, 0));
  }

  Status log_transition(const JobRecord& job, JobState from) {
    return exec(
               "INSERT INTO transitions(job_id, attempt, from_state, to_state, at_ms, reason) "
               "VALUES ($1, $2, $3, $4, $5, $6)",
               {job.id.value(), num(static_cast<int64_t>(job.attempt)),
                num(static_cast<int64_t>(from)), num(static_cast<int64_t>(job.state)),
                num(job.updated_ms),
                job.error_code.empty() ? std::string() : job.error_code + ": " + job.error_message})
        .status();
  }

  Status write_back(const JobRecord& before, const JobRecord& after) {
    SCANRIG_RETURN_IF_ERROR(exec(kPgUpdateSql, row_params(after)).status());
    if (before.state != after.state || before.attempt != after.attempt) {
      SCANRIG_RETURN_IF_ERROR(log_transition(after, before.state));
    }
    return absl::OkStatus();
  }
};

PgJobStore::PgJobStore() : impl_(std::make_unique<Impl>()) {}
PgJobStore::~PgJobStore() = default;

Status PgJobStore::open(const std::string& conninfo) {
  std::lock_guard lock(mutex_);
  if (impl_->conn) return absl::FailedPreconditionError("job store already open");
  impl_->conninfo = conninfo;
  SCANRIG_RETURN_IF_ERROR(impl_->connected());
  SCANRIG_RETURN_IF_ERROR(impl_->exec("SET client_min_messages = warning").status());
  // An acknowledged submit survives a crash of the database server: every commit of this
  // session waits for its WAL flush, whatever the server's default.
  SCANRIG_RETURN_IF_ERROR(impl_->exec("SET synchronous_commit = on").status());
  return impl_->txn([&]() -> Status {
    // The lock first: it serializes front ends starting at once, even the table's creation.
    SCANRIG_RETURN_IF_ERROR(impl_->exec(kMigrationLock).status());
    SCANRIG_RETURN_IF_ERROR(
        impl_->exec("CREATE TABLE IF NOT EXISTS scanrig_schema (version INTEGER NOT NULL)")
            .status());
    SCANRIG_ASSIGN_OR_RETURN(Result v, impl_->exec("SELECT version FROM scanrig_schema"));
    int version = 0;
    if (v.rows() == 0) {
      SCANRIG_RETURN_IF_ERROR(impl_->exec("INSERT INTO scanrig_schema VALUES (0)").status());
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
      SCANRIG_RETURN_IF_ERROR(impl_->exec(kMigrations[static_cast<size_t>(step)]).status());
    }
    return impl_->exec("UPDATE scanrig_schema SET version = $1", {num(int64_t{latest})}).status();
  });
}

StatusOr<int> PgJobStore::schema_version() {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(Result v, impl_->exec("SELECT version FROM scanrig_schema"));
  if (v.rows() == 0) return 0;
  return static_cast<int>(v.i64(0, 0));
}

StatusOr<InsertOutcome> PgJobStore::insert_job(const JobRecord& job) {
  std::lock_guard lock(mutex_);
  return impl_->txn([&]() -> StatusOr<InsertOutcome> {
    // ON CONFLICT over the per-tenant unique index: of two front ends given one key at once,
    // the second waits for the first's commit and inserts nothing.
    SCANRIG_ASSIGN_OR_RETURN(
        Result inserted,
        impl_->exec(std::string(kPgInsertSql) +
                        " ON CONFLICT (tenant, idem_key) WHERE idem_key IS NOT NULL DO NOTHING "
                        "RETURNING seq",
                    row_params(job)));
    if (inserted.rows() == 0) {
      SCANRIG_ASSIGN_OR_RETURN(auto existing,
                               impl_->select_one("tenant = $1 AND idem_key = $2",
                                                 {job.tenant.value(), job.idempotency_key}));
      if (!existing) return absl::InternalError("idempotency key conflict without a job");
      return InsertOutcome{std::move(*existing), false};
    }
    SCANRIG_ASSIGN_OR_RETURN(auto stored, impl_->select_one("id = $1", {job.id.value()}));
    if (!stored) return absl::InternalError("inserted job vanished");
    SCANRIG_RETURN_IF_ERROR(impl_->log_transition(*stored, JobState::kUnspecified));
    return InsertOutcome{std::move(*stored), true};
  });
}

StatusOr<std::optional<JobRecord>> PgJobStore::find_job(const JobId& id) {
  std::lock_guard lock(mutex_);
  return impl_->select_one("id = $1", {id.value()});
}

StatusOr<std::optional<JobRecord>> PgJobStore::find_by_key(const TenantId& tenant,
                                                           const std::string& key) {
  std::lock_guard lock(mutex_);
  return impl_->select_one("tenant = $1 AND idem_key = $2", {tenant.value(), key});
}

StatusOr<std::vector<JobRecord>> PgJobStore::list_jobs(const ListQuery& query) {
  std::lock_guard lock(mutex_);
  std::string sql = std::string("SELECT ") + kPgColumns + " FROM jobs WHERE TRUE";
  std::vector<Param> params;
  // Appended piece by piece: "x" + std::string trips GCC 12's -Wrestrict here.
  auto where = [&](const char* clause, std::string value) {
    params.push_back(std::move(value));
    sql.append(clause);
    sql.push_back('$');
    sql.append(std::to_string(params.size()));
  };
  if (query.tenant) where(" AND tenant = ", query.tenant->value());
  if (query.state) where(" AND state = ", num(static_cast<int64_t>(*query.state)));
  if (query.before_seq > 0) where(" AND seq < ", num(query.before_seq));
  where(" ORDER BY seq DESC LIMIT ", num(static_cast<int64_t>(query.limit)));
  SCANRIG_ASSIGN_OR_RETURN(Result r, impl_->exec(sql, params));
  return read_rows(r);
}

StatusOr<JobRecord> PgJobStore::update_job(const JobId& id, const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  return impl_->txn([&]() -> StatusOr<JobRecord> {
    SCANRIG_ASSIGN_OR_RETURN(auto job, impl_->select_one("id = $1 FOR UPDATE", {id.value()}));
    if (!job) return absl::NotFoundError("job " + id.value() + " not found");
    JobRecord updated = *job;
    SCANRIG_RETURN_IF_ERROR(mutate(updated));
    SCANRIG_RETURN_IF_ERROR(impl_->write_back(*job, updated));
    return updated;
  });
}

StatusOr<std::optional<JobRecord>> PgJobStore::claim_next(int64_t now_ms,
                                                          const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  return impl_->txn([&]() -> StatusOr<std::optional<JobRecord>> {
    SCANRIG_ASSIGN_OR_RETURN(
        auto job, impl_->select_one("state = 1 AND not_before_ms <= $1 ORDER BY seq LIMIT 1 "
                                    "FOR UPDATE SKIP LOCKED",
                                    {num(now_ms)}));
    if (!job) return std::optional<JobRecord>();
    JobRecord updated = *job;
    SCANRIG_RETURN_IF_ERROR(mutate(updated));
    SCANRIG_RETURN_IF_ERROR(impl_->write_back(*job, updated));
    return std::optional<JobRecord>(std::move(updated));
  });
}

StatusOr<std::vector<JobRecord>> PgJobStore::rescue_expired(int64_t now_ms, int limit,
                                                            const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  return impl_->txn([&]() -> StatusOr<std::vector<JobRecord>> {
    // SKIP LOCKED: a job another front end is rescuing (or a worker renewing) right now is
    // left to it; FOR UPDATE re-checks the condition on the row's latest version.
    SCANRIG_ASSIGN_OR_RETURN(
        Result r, impl_->exec(std::string("SELECT ") + kPgColumns +
                                  " FROM jobs WHERE state = 2 AND lease_expires_ms < $1 ORDER "
                                  "BY lease_expires_ms LIMIT $2 FOR UPDATE SKIP LOCKED",
                              {num(now_ms), num(static_cast<int64_t>(limit))}));
    std::vector<JobRecord> rescued;
    for (const JobRecord& job : read_rows(r)) {
      JobRecord updated = job;
      SCANRIG_RETURN_IF_ERROR(mutate(updated));
      // Conditional on the attempt seen expired: written only if no one ended it first.
      std::vector<Param> params = row_params(updated);
      params.push_back(num(static_cast<int64_t>(job.attempt)));
      params.push_back(job.lease_token.value());
      params.push_back(num(now_ms));
      SCANRIG_ASSIGN_OR_RETURN(
          Result written,
          impl_->exec(std::string(kPgUpdateSql) +
                          " AND state = 2 AND attempt = $30 AND lease_token = $31 AND "
                          "lease_expires_ms < $32",
                      params));
      if (written.affected() != 1) continue;
      SCANRIG_RETURN_IF_ERROR(impl_->log_transition(updated, job.state));
      rescued.push_back(std::move(updated));
    }
    return rescued;
  });
}

StatusOr<std::optional<int64_t>> PgJobStore::next_eligible_ms() {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, impl_->exec("SELECT MIN(not_before_ms), COUNT(*) FROM jobs WHERE state = 1"));
  if (r.rows() == 0 || r.i64(0, 1) == 0) return std::optional<int64_t>();
  return std::optional<int64_t>(r.i64(0, 0));
}

Status PgJobStore::put_attempt_artifact(const JobId& id, int attempt,
                                        const ArtifactRecord& artifact) {
  std::lock_guard lock(mutex_);
  return impl_
      ->exec(
          "INSERT INTO attempt_artifacts(job_id, attempt, name, size, digest) VALUES ($1, $2, "
          "$3, $4, $5) ON CONFLICT (job_id, attempt, name) DO UPDATE SET size = EXCLUDED.size, "
          "digest = EXCLUDED.digest",
          {id.value(), num(static_cast<int64_t>(attempt)), artifact.name, num(artifact.size),
           artifact.digest.value()})
      .status();
}

StatusOr<std::vector<ArtifactRecord>> PgJobStore::attempt_artifacts(const JobId& id, int attempt) {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, impl_->exec("SELECT name, size, digest FROM attempt_artifacts WHERE job_id = $1 "
                            "AND attempt = $2 ORDER BY name",
                            {id.value(), num(static_cast<int64_t>(attempt))}));
  std::vector<ArtifactRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    out.push_back({r.text(i, 0), r.i64(i, 1), BlobDigest(r.text(i, 2))});
  }
  return out;
}

StatusOr<std::vector<TransitionRecord>> PgJobStore::transitions(const JobId& id) {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, impl_->exec("SELECT attempt, from_state, to_state, at_ms, reason FROM transitions "
                            "WHERE job_id = $1 ORDER BY id",
                            {id.value()}));
  std::vector<TransitionRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    out.push_back({id, static_cast<int>(r.i64(i, 0)), static_cast<JobState>(r.i64(i, 1)),
                   static_cast<JobState>(r.i64(i, 2)), r.i64(i, 3), r.text(i, 4)});
  }
  return out;
}

StatusOr<std::vector<JobRecord>> PgJobStore::finished_jobs(const FinishedPage& page) {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, impl_->exec(std::string("SELECT ") + kPgColumns +
                                " FROM jobs WHERE finished_ms > 0 AND finished_ms < $1 AND "
                                "(finished_ms > $2 OR (finished_ms = $2 AND seq > $3)) "
                                "ORDER BY finished_ms, seq LIMIT $4",
                            {num(page.finished_before_ms), num(page.after_finished_ms),
                             num(page.after_seq), num(static_cast<int64_t>(page.limit))}));
  return read_rows(r);
}

Status PgJobStore::delete_job(const JobId& id) {
  std::lock_guard lock(mutex_);
  return impl_->txn([&]() -> Status {
    SCANRIG_RETURN_IF_ERROR(
        impl_->exec("DELETE FROM attempt_artifacts WHERE job_id = $1", {id.value()}).status());
    SCANRIG_RETURN_IF_ERROR(
        impl_->exec("DELETE FROM transitions WHERE job_id = $1", {id.value()}).status());
    SCANRIG_ASSIGN_OR_RETURN(Result r, impl_->exec("DELETE FROM jobs WHERE id = $1", {id.value()}));
    if (r.affected() == 0) return absl::NotFoundError("job " + id.value() + " not found");
    return absl::OkStatus();
  });
}

StatusOr<std::vector<BlobDigest>> PgJobStore::referenced_blobs() {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(Result r, impl_->exec(kPgKeptBlobsSql, {std::string()}));
  std::vector<BlobDigest> out;
  for (int i = 0; i < r.rows(); ++i) out.emplace_back(r.text(i, 0));
  return out;
}

StatusOr<int64_t> PgJobStore::tenant_bytes(const TenantId& tenant) {
  std::lock_guard lock(mutex_);
  SCANRIG_ASSIGN_OR_RETURN(
      Result r,
      impl_->exec(std::string("SELECT COALESCE(SUM(size), 0) FROM (") + kPgKeptBlobsSql + ") kept",
                  {tenant.value()}));
  return r.rows() == 0 ? int64_t{0} : r.i64(0, 0);
}

Status PgJobStore::ping() {
  std::lock_guard lock(mutex_);
  return impl_->exec("SELECT 1").status();
}

}  // namespace scanrig::service
