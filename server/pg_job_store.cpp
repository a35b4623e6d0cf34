#include "server/pg_job_store.h"

#include <optional>

#include "server/job_record_json.h"
#include "server/pg_connection.h"
#include "server/pg_listener.h"

namespace scanrig::service {
namespace {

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

// The insert, its transitions row and (for a QUEUED job) the NOTIFY, in one statement: one
// round trip, and atomic without BEGIN ... COMMIT. pg_notify's notification, like NOTIFY's,
// is delivered only when the statement's transaction commits.
std::string insert_logged_sql(const std::string& origin) {
  return std::string("WITH ins AS (") + kPgInsertSql +
         " ON CONFLICT (tenant, idem_key) WHERE idem_key IS NOT NULL DO NOTHING RETURNING " +
         kPgColumns +
         "), logged AS (INSERT INTO transitions(job_id, attempt, from_state, to_state, at_ms, "
         "reason) SELECT id, attempt, 0, state, updated_ms, CASE WHEN error_code = '' THEN '' "
         "ELSE error_code || ': ' || error_message END FROM ins) SELECT " +
         kPgColumns + ", CASE WHEN state = 1 THEN pg_notify('" + kQueuedChannel + "', '" + origin +
         "') END FROM ins";
}

// The write-back of a read-modify-write: the row, and when the state or attempt changed its
// transitions row ($30 from_state, $31 reason), and when the job became QUEUED the NOTIFY, in
// one statement.
std::string write_back_sql(bool logged, bool announced, const std::string& origin) {
  std::string sql = std::string("WITH u AS (") + kPgUpdateSql + " RETURNING id)";
  if (logged) {
    sql +=
        ", logged AS (INSERT INTO transitions(job_id, attempt, from_state, to_state, at_ms, "
        "reason) SELECT id, $11, $30, $5, $27, $31 FROM u)";
  }
  sql += " SELECT id";
  if (announced) sql += std::string(", pg_notify('") + kQueuedChannel + "', '" + origin + "')";
  return sql + " FROM u";
}

// The blobs a job keeps, as in the SQLite store: its scan, and its current attempt's artifacts.
constexpr const char* kPgKeptBlobsSql =
    "SELECT scan_digest AS digest, scan_size AS size FROM jobs WHERE files_deleted_ms = 0 AND "
    "($1 = '' OR tenant = $1) "
    "UNION ALL SELECT a.digest, a.size FROM attempt_artifacts a JOIN jobs j ON a.job_id = j.id "
    "AND a.attempt = j.attempt WHERE j.files_deleted_ms = 0 AND ($1 = '' OR j.tenant = $1)";

using Param = PgParam;
using Result = PgResult;

std::string num(int64_t v) { return pg_num(v); }
std::string num(double v) { return pg_num(v); }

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

namespace {

// A store's statements that announce a queued job: their NOTIFY payload is its origin.
struct Announcing {
  explicit Announcing(std::string from)
      : origin(std::move(from)),
        insert(insert_logged_sql(origin)),
        write_back{{write_back_sql(false, false, origin), write_back_sql(false, true, origin)},
                   {write_back_sql(true, false, origin), write_back_sql(true, true, origin)}} {}

  std::string origin;
  std::string insert;
  std::string write_back[2][2];  // [logged][announced]
};

// One call's connection, taken from the pool for the length of the call.
class Session {
 public:
  Session(PgPool::Handle db, const Announcing& sql) : db_(std::move(db)), sql_(sql) {}
  Session(Session&& o) noexcept : db_(std::move(o.db_)), sql_(o.sql_), open_(o.open_) {
    o.open_ = false;
  }
  Session& operator=(Session&&) = delete;
  // A read-modify-write left before its commit (a failed mutation, an error) is rolled back.
  ~Session() {
    if (open_) rollback();
  }

  // BEGIN and the SELECT of a read-modify-write (FOR UPDATE), in one round trip.
  StatusOr<std::optional<JobRecord>> begin_select(const std::string& where,
                                                  const std::vector<Param>& params) {
    static const std::string kBegin = "BEGIN";
    static const std::vector<Param> kNone;
    const std::string sql = std::string("SELECT ") + kPgColumns + " FROM jobs WHERE " + where;
    open_ = true;
    SCANRIG_ASSIGN_OR_RETURN(auto r, db_->exec_together({{kBegin, kNone}, {sql, params}}));
    if (r[1].rows() == 0) return std::optional<JobRecord>();
    return std::optional<JobRecord>(read_row(r[1], 0));
  }

  // The write-back of the job begin_select read and COMMIT, in one round trip.
  Status write_back_and_commit(const JobRecord& before, const JobRecord& after) {
    static const std::string kCommit = "COMMIT";
    static const std::vector<Param> kNone;
    const bool logged = before.state != after.state || before.attempt != after.attempt;
    const bool announced = after.state == JobState::kQueued && before.state != JobState::kQueued;
    std::vector<Param> params = row_params(after);
    if (logged) {
      params.push_back(num(static_cast<int64_t>(before.state)));
      params.push_back(transition_reason(after));
    }
    SCANRIG_RETURN_IF_ERROR(
        db_->exec_together({{sql_.write_back[logged][announced], params}, {kCommit, kNone}})
            .status());
    open_ = false;
    return absl::OkStatus();
  }

  void rollback() {
    open_ = false;
    if (db_->in_transaction()) (void)exec("ROLLBACK");
  }

  StatusOr<Result> exec(const std::string& sql, const std::vector<Param>& params = {}) {
    return db_->exec(sql, params);
  }

  template <typename F>
  auto txn(F&& body) -> decltype(body()) {
    return db_->txn(std::forward<F>(body));
  }

  StatusOr<std::optional<JobRecord>> select_one(const std::string& where,
                                                const std::vector<Param>& params) {
    SCANRIG_ASSIGN_OR_RETURN(
        Result r, exec(std::string("SELECT ") + kPgColumns + " FROM jobs WHERE " + where, params));
    if (r.rows() == 0) return std::optional<JobRecord>();
    return std::optional<JobRecord>(read_row(r, 0));
  }

  static std::string transition_reason(const JobRecord& job) {
    return job.error_code.empty() ? std::string() : job.error_code + ": " + job.error_message;
  }

  Status log_transition(const JobRecord& job, JobState from) {
    return exec(
               "INSERT INTO transitions(job_id, attempt, from_state, to_state, at_ms, reason) "
               "VALUES ($1, $2, $3, $4, $5, $6)",
               {job.id.value(), num(static_cast<int64_t>(job.attempt)),
                num(static_cast<int64_t>(from)), num(static_cast<int64_t>(job.state)),
                num(job.updated_ms), transition_reason(job)})
        .status();
  }

  // A job became QUEUED: NOTIFY, delivered to every listening front end when (and only if)
  // this transaction commits (server/pg_listener.h).
  Status announce_if_queued(const JobRecord& before, const JobRecord& after) {
    if (after.state != JobState::kQueued || before.state == JobState::kQueued) {
      return absl::OkStatus();
    }
    return exec("SELECT pg_notify($1, $2)", {std::string(kQueuedChannel), sql_.origin}).status();
  }

  const Announcing& sql() const { return sql_; }

 private:
  PgPool::Handle db_;
  const Announcing& sql_;
  bool open_ = false;  // a transaction begun by begin_select and not yet ended
};

}  // namespace

struct PgJobStore::Impl {
  std::unique_ptr<PgPool> pool;
  Announcing sql{random_hex(8)};

  StatusOr<Session> session() {
    if (!pool) return absl::FailedPreconditionError("job store not open");
    return Session(pool->take(), sql);
  }
};

PgJobStore::PgJobStore() : impl_(std::make_unique<Impl>()) {}
PgJobStore::~PgJobStore() = default;

Status PgJobStore::open(const std::string& conninfo, int connections) {
  if (impl_->pool) return absl::FailedPreconditionError("job store already open");
  if (connections < 1) return absl::InvalidArgumentError("need at least one connection");
  // An acknowledged submit survives a crash of the database server: every commit waits for
  // its WAL flush, whatever the server's default.
  impl_->pool = std::make_unique<PgPool>(conninfo, connections,
                                         std::vector<std::string>{"SET synchronous_commit = on"});
  PgPool::Handle db = impl_->pool->take();
  SCANRIG_RETURN_IF_ERROR(db->connect());
  return pg_migrate(*db);
}

const std::string& PgJobStore::origin() const { return impl_->sql.origin; }

StatusOr<int> PgJobStore::schema_version() {
  if (!impl_->pool) return absl::FailedPreconditionError("job store not open");
  PgPool::Handle db = impl_->pool->take();
  return pg_schema_version(*db);
}

StatusOr<InsertOutcome> PgJobStore::insert_job(const JobRecord& job) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  // ON CONFLICT over the per-tenant unique index: of two front ends given one key at once,
  // the second waits for the first's commit and inserts nothing; it then reads the first's
  // job (committed, so visible to its next statement).
  SCANRIG_ASSIGN_OR_RETURN(Result inserted, s.exec(s.sql().insert, row_params(job)));
  if (inserted.rows() == 1) return InsertOutcome{read_row(inserted, 0), true};
  SCANRIG_ASSIGN_OR_RETURN(auto existing, s.select_one("tenant = $1 AND idem_key = $2",
                                                       {job.tenant.value(), job.idempotency_key}));
  if (!existing) return absl::InternalError("idempotency key conflict without a job");
  return InsertOutcome{std::move(*existing), false};
}

StatusOr<std::optional<JobRecord>> PgJobStore::find_job(const JobId& id) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s.select_one("id = $1", {id.value()});
}

StatusOr<std::optional<JobRecord>> PgJobStore::find_by_key(const TenantId& tenant,
                                                           const std::string& key) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s.select_one("tenant = $1 AND idem_key = $2", {tenant.value(), key});
}

StatusOr<std::vector<JobRecord>> PgJobStore::list_jobs(const ListQuery& query) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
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
  SCANRIG_ASSIGN_OR_RETURN(Result r, s.exec(sql, params));
  return read_rows(r);
}

StatusOr<JobRecord> PgJobStore::update_job(const JobId& id, const JobMutation& mutate) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(auto job, s.begin_select("id = $1 FOR UPDATE", {id.value()}));
  if (!job) return absl::NotFoundError("job " + id.value() + " not found");
  JobRecord updated = *job;
  SCANRIG_RETURN_IF_ERROR(mutate(updated));
  SCANRIG_RETURN_IF_ERROR(s.write_back_and_commit(*job, updated));
  return updated;
}

StatusOr<std::optional<JobRecord>> PgJobStore::claim_next(int64_t now_ms,
                                                          const JobMutation& mutate) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(auto job,
                           s.begin_select("state = 1 AND not_before_ms <= $1 ORDER BY seq LIMIT 1 "
                                          "FOR UPDATE SKIP LOCKED",
                                          {num(now_ms)}));
  if (!job) return std::optional<JobRecord>();  // the empty transaction is rolled back
  JobRecord updated = *job;
  SCANRIG_RETURN_IF_ERROR(mutate(updated));
  SCANRIG_RETURN_IF_ERROR(s.write_back_and_commit(*job, updated));
  return std::optional<JobRecord>(std::move(updated));
}

StatusOr<std::vector<JobRecord>> PgJobStore::rescue_expired(int64_t now_ms, int limit,
                                                            const JobMutation& mutate) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s.txn([&]() -> StatusOr<std::vector<JobRecord>> {
    // SKIP LOCKED: a job another front end is rescuing (or a worker renewing) right now is
    // left to it; FOR UPDATE re-checks the condition on the row's latest version.
    SCANRIG_ASSIGN_OR_RETURN(
        Result r, s.exec(std::string("SELECT ") + kPgColumns +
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
          Result written, s.exec(std::string(kPgUpdateSql) +
                                     " AND state = 2 AND attempt = $30 AND lease_token = $31 AND "
                                     "lease_expires_ms < $32",
                                 params));
      if (written.affected() != 1) continue;
      SCANRIG_RETURN_IF_ERROR(s.log_transition(updated, job.state));
      SCANRIG_RETURN_IF_ERROR(s.announce_if_queued(job, updated));
      rescued.push_back(std::move(updated));
    }
    return rescued;
  });
}

StatusOr<std::optional<int64_t>> PgJobStore::next_eligible_ms() {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(Result r,
                           s.exec("SELECT MIN(not_before_ms), COUNT(*) FROM jobs WHERE state = 1"));
  if (r.rows() == 0 || r.i64(0, 1) == 0) return std::optional<int64_t>();
  return std::optional<int64_t>(r.i64(0, 0));
}

StatusOr<JobCounts> PgJobStore::job_counts(int64_t now_ms) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(Result r,
                           s.exec("SELECT state, COUNT(*), COUNT(*) FILTER (WHERE state = 1 AND "
                                  "not_before_ms <= $1) FROM jobs GROUP BY state",
                                  {num(now_ms)}));
  JobCounts counts;
  for (int row = 0; row < r.rows(); ++row) {
    counts.by_state[static_cast<JobState>(r.i64(row, 0))] = r.i64(row, 1);
    counts.eligible += r.i64(row, 2);
  }
  return counts;
}

Status PgJobStore::put_attempt_artifact(const JobId& id, int attempt,
                                        const ArtifactRecord& artifact) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s
      .exec(
          "INSERT INTO attempt_artifacts(job_id, attempt, name, size, digest) VALUES ($1, $2, "
          "$3, $4, $5) ON CONFLICT (job_id, attempt, name) DO UPDATE SET size = EXCLUDED.size, "
          "digest = EXCLUDED.digest",
          {id.value(), num(static_cast<int64_t>(attempt)), artifact.name, num(artifact.size),
           artifact.digest.value()})
      .status();
}

StatusOr<std::vector<ArtifactRecord>> PgJobStore::attempt_artifacts(const JobId& id, int attempt) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, s.exec("SELECT name, size, digest FROM attempt_artifacts WHERE job_id = $1 "
                       "AND attempt = $2 ORDER BY name",
                       {id.value(), num(static_cast<int64_t>(attempt))}));
  std::vector<ArtifactRecord> out;
  for (int i = 0; i < r.rows(); ++i) {
    out.push_back({r.text(i, 0), r.i64(i, 1), BlobDigest(r.text(i, 2))});
  }
  return out;
}

StatusOr<std::vector<TransitionRecord>> PgJobStore::transitions(const JobId& id) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(
      Result r, s.exec("SELECT attempt, from_state, to_state, at_ms, reason FROM transitions "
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
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(Result r,
                           s.exec(std::string("SELECT ") + kPgColumns +
                                      " FROM jobs WHERE finished_ms > 0 AND finished_ms < $1 AND "
                                      "(finished_ms > $2 OR (finished_ms = $2 AND seq > $3)) "
                                      "ORDER BY finished_ms, seq LIMIT $4",
                                  {num(page.finished_before_ms), num(page.after_finished_ms),
                                   num(page.after_seq), num(static_cast<int64_t>(page.limit))}));
  return read_rows(r);
}

Status PgJobStore::delete_job(const JobId& id) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s.txn([&]() -> Status {
    SCANRIG_RETURN_IF_ERROR(
        s.exec("DELETE FROM attempt_artifacts WHERE job_id = $1", {id.value()}).status());
    SCANRIG_RETURN_IF_ERROR(
        s.exec("DELETE FROM transitions WHERE job_id = $1", {id.value()}).status());
    SCANRIG_ASSIGN_OR_RETURN(Result r, s.exec("DELETE FROM jobs WHERE id = $1", {id.value()}));
    if (r.affected() == 0) return absl::NotFoundError("job " + id.value() + " not found");
    return absl::OkStatus();
  });
}

StatusOr<std::vector<BlobDigest>> PgJobStore::referenced_blobs() {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(Result r, s.exec(kPgKeptBlobsSql, {std::string()}));
  std::vector<BlobDigest> out;
  for (int i = 0; i < r.rows(); ++i) out.emplace_back(r.text(i, 0));
  return out;
}

StatusOr<int64_t> PgJobStore::tenant_bytes(const TenantId& tenant) {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  SCANRIG_ASSIGN_OR_RETURN(Result r, s.exec(std::string("SELECT COALESCE(SUM(size), 0) FROM (") +
                                                kPgKeptBlobsSql + ") kept",
                                            {tenant.value()}));
  return r.rows() == 0 ? int64_t{0} : r.i64(0, 0);
}

Status PgJobStore::ping() {
  SCANRIG_ASSIGN_OR_RETURN(Session s, impl_->session());
  return s.exec("SELECT 1").status();
}

}  // namespace scanrig::service
