#include "server/sqlite_job_store.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <cstring>
#include <filesystem>

#include "server/job_record_json.h"

namespace scanrig::service {
namespace {

// 1: the first schema. 2: jobs.files_deleted_ms (retention), added to a version-1 file at open.
constexpr int kSchemaVersion = 2;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  tenant TEXT NOT NULL,
  idem_key TEXT,
  request_digest TEXT NOT NULL,
  state INTEGER NOT NULL,
  template TEXT NOT NULL,
  settings TEXT NOT NULL,
  landmarks TEXT NOT NULL,
  scan_digest TEXT NOT NULL,
  scan_size INTEGER NOT NULL,
  attempt INTEGER NOT NULL,
  max_attempts INTEGER NOT NULL,
  lease_token TEXT NOT NULL,
  lease_worker TEXT NOT NULL,
  lease_expires_ms INTEGER NOT NULL,
  not_before_ms INTEGER NOT NULL,
  stage TEXT NOT NULL,
  fraction REAL NOT NULL,
  progress_message TEXT NOT NULL,
  progress_ms INTEGER NOT NULL,
  error_code TEXT NOT NULL,
  error_message TEXT NOT NULL,
  error_retryable INTEGER NOT NULL,
  artifacts_json TEXT NOT NULL,
  levels_json TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL,
  finished_ms INTEGER NOT NULL,
  files_deleted_ms INTEGER NOT NULL DEFAULT 0);
CREATE UNIQUE INDEX IF NOT EXISTS jobs_idem ON jobs(tenant, idem_key) WHERE idem_key IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_queue ON jobs(state, not_before_ms, seq);
CREATE INDEX IF NOT EXISTS jobs_tenant ON jobs(tenant, seq);
CREATE TABLE IF NOT EXISTS attempt_artifacts (
  job_id TEXT NOT NULL,
  attempt INTEGER NOT NULL,
  name TEXT NOT NULL,
  size INTEGER NOT NULL,
  digest TEXT NOT NULL,
  PRIMARY KEY (job_id, attempt, name));
CREATE TABLE IF NOT EXISTS transitions (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id TEXT NOT NULL,
  attempt INTEGER NOT NULL,
  from_state INTEGER NOT NULL,
  to_state INTEGER NOT NULL,
  at_ms INTEGER NOT NULL,
  reason TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS transitions_job ON transitions(job_id, id);
)sql";

// After the columns of every version exist: what the retention sweep reads by age.
constexpr const char* kIndexesOfLaterVersions = R"sql(
CREATE INDEX IF NOT EXISTS jobs_finished ON jobs(finished_ms) WHERE finished_ms > 0;
)sql";

constexpr const char* kColumns =
    "seq, id, tenant, idem_key, request_digest, state, template, settings, landmarks, "
    "scan_digest, scan_size, attempt, max_attempts, lease_token, lease_worker, "
    "lease_expires_ms, not_before_ms, stage, fraction, progress_message, progress_ms, "
    "error_code, error_message, error_retryable, artifacts_json, levels_json, created_ms, "
    "updated_ms, finished_ms, files_deleted_ms";

// A prepared statement, finalized on scope exit. Binding is 1-based, columns 0-based.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Status prepared() const {
    if (rc_ == SQLITE_OK) return absl::OkStatus();
    return absl::InternalError(std::string("sqlite prepare: ") + sqlite3_errmsg(db_));
  }
  void bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void bind(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  void bind_null(int i) { sqlite3_bind_null(stmt_, i); }
  /// SQLITE_ROW or SQLITE_DONE as OK results; anything else an error.
  StatusOr<bool> step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return error(rc);
  }
  Status error(int rc) const {
    const std::string msg = std::string("sqlite: ") + sqlite3_errmsg(db_);
    if (rc == SQLITE_CONSTRAINT) return absl::AlreadyExistsError(msg);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) return absl::UnavailableError(msg);
    return absl::InternalError(msg);
  }
  std::string text(int c) const {
    const auto* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<size_t>(sqlite3_column_bytes(stmt_, c)))
             : std::string();
  }
  int64_t i64(int c) const { return sqlite3_column_int64(stmt_, c); }
  double f64(int c) const { return sqlite3_column_double(stmt_, c); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
};

Status exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown";
    sqlite3_free(err);
    return absl::InternalError(std::string("sqlite: ") + msg +
                               " in: " + std::string(sql).substr(0, 60));
  }
  return absl::OkStatus();
}

JobRecord read_row(const Stmt& s) {
  JobRecord j;
  int c = 0;
  j.seq = s.i64(c++);
  j.id = JobId(s.text(c++));
  j.tenant = TenantId(s.text(c++));
  j.idempotency_key = s.text(c++);
  j.request_digest = s.text(c++);
  j.state = static_cast<JobState>(s.i64(c++));
  j.template_name = s.text(c++);
  j.settings_json = s.text(c++);
  j.landmarks_json = s.text(c++);
  j.scan_digest = BlobDigest(s.text(c++));
  j.scan_size = s.i64(c++);
  j.attempt = static_cast<int>(s.i64(c++));
  j.max_attempts = static_cast<int>(s.i64(c++));
  j.lease_token = LeaseToken(s.text(c++));
  j.lease_worker = WorkerId(s.text(c++));
  j.lease_expires_ms = s.i64(c++);
  j.not_before_ms = s.i64(c++);
  j.stage = s.text(c++);
  j.fraction = s.f64(c++);
  j.progress_message = s.text(c++);
  j.progress_ms = s.i64(c++);
  j.error_code = s.text(c++);
  j.error_message = s.text(c++);
  j.error_retryable = s.i64(c++) != 0;
  j.artifacts = artifacts_from_json(s.text(c++));
  j.levels = levels_from_json(s.text(c++));
  j.created_ms = s.i64(c++);
  j.updated_ms = s.i64(c++);
  j.finished_ms = s.i64(c++);
  j.files_deleted_ms = s.i64(c++);
  return j;
}

// Every row a SELECT of kColumns gives.
StatusOr<std::vector<JobRecord>> read_rows(Stmt& s) {
  std::vector<JobRecord> out;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) break;
    out.push_back(read_row(s));
  }
  return out;
}

// Binds every column but seq, as ?1 (id) .. ?29 (files_deleted_ms).
void bind_row(Stmt& s, const JobRecord& j) {
  int i = 1;
  s.bind(i++, j.id.value());
  s.bind(i++, j.tenant.value());
  if (j.idempotency_key.empty()) {
    s.bind_null(i++);
  } else {
    s.bind(i++, j.idempotency_key);
  }
  s.bind(i++, j.request_digest);
  s.bind(i++, static_cast<int64_t>(j.state));
  s.bind(i++, j.template_name);
  s.bind(i++, j.settings_json);
  s.bind(i++, j.landmarks_json);
  s.bind(i++, j.scan_digest.value());
  s.bind(i++, j.scan_size);
  s.bind(i++, static_cast<int64_t>(j.attempt));
  s.bind(i++, static_cast<int64_t>(j.max_attempts));
  s.bind(i++, j.lease_token.value());
  s.bind(i++, j.lease_worker.value());
  s.bind(i++, j.lease_expires_ms);
  s.bind(i++, j.not_before_ms);
  s.bind(i++, j.stage);
  s.bind(i++, j.fraction);
  s.bind(i++, j.progress_message);
  s.bind(i++, j.progress_ms);
  s.bind(i++, j.error_code);
  s.bind(i++, j.error_message);
  s.bind(i++, static_cast<int64_t>(j.error_retryable ? 1 : 0));
  s.bind(i++, artifacts_to_json(j.artifacts));
  s.bind(i++, levels_to_json(j.levels));
  s.bind(i++, j.created_ms);
  s.bind(i++, j.updated_ms);
  s.bind(i++, j.finished_ms);
  s.bind(i++, j.files_deleted_ms);
}

constexpr const char* kInsertSql =
    "INSERT INTO jobs(id, tenant, idem_key, request_digest, state, template, settings, "
    "landmarks, scan_digest, scan_size, attempt, max_attempts, lease_token, lease_worker, "
    "lease_expires_ms, not_before_ms, stage, fraction, progress_message, progress_ms, "
    "error_code, error_message, error_retryable, artifacts_json, levels_json, created_ms, "
    "updated_ms, finished_ms, files_deleted_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, "
    "?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, "
    "?29)";

constexpr const char* kUpdateSql =
    "UPDATE jobs SET tenant = ?2, idem_key = ?3, request_digest = ?4, state = ?5, template = ?6, "
    "settings = ?7, landmarks = ?8, scan_digest = ?9, scan_size = ?10, attempt = ?11, "
    "max_attempts = ?12, lease_token = ?13, lease_worker = ?14, lease_expires_ms = ?15, "
    "not_before_ms = ?16, stage = ?17, fraction = ?18, progress_message = ?19, "
    "progress_ms = ?20, error_code = ?21, error_message = ?22, error_retryable = ?23, "
    "artifacts_json = ?24, levels_json = ?25, created_ms = ?26, updated_ms = ?27, "
    "finished_ms = ?28, files_deleted_ms = ?29 WHERE id = ?1";

// Network file systems break SQLite's locking and WAL (shared memory): refuse them.
Status check_local_filesystem(const std::string& dir) {
  struct statfs fs {};
  if (statfs(dir.c_str(), &fs) != 0) return absl::OkStatus();  // let sqlite report it
  const auto type = static_cast<unsigned long>(fs.f_type);
  if (type == 0x6969UL /*NFS*/ || type == 0x517BUL /*SMB*/ || type == 0xFF534D42UL /*CIFS*/ ||
      type == 0xFE534D42UL /*SMB2*/) {
    return absl::FailedPreconditionError("job database folder " + dir +
                                         " is on a network file system; SQLite WAL needs a "
                                         "local disk");
  }
  return absl::OkStatus();
}

}  // namespace

struct SqliteJobStore::Impl {
  sqlite3* db = nullptr;
  int lock_fd = -1;
  bool read_only = false;

  ~Impl() {
    if (db) sqlite3_close(db);
    if (lock_fd >= 0) close(lock_fd);
  }

  // Runs `body` inside BEGIN IMMEDIATE ... COMMIT, rolling back on error.
  template <typename F>
  auto write_txn(F&& body) -> decltype(body()) {
    if (read_only) return absl::FailedPreconditionError("job store opened read-only");
    SCANRIG_RETURN_IF_ERROR(exec(db, "BEGIN IMMEDIATE"));
    auto result = body();
    if (!result.ok()) {
      (void)exec(db, "ROLLBACK");
      return result;
    }
    if (Status s = exec(db, "COMMIT"); !s.ok()) {
      (void)exec(db, "ROLLBACK");
      return s;
    }
    return result;
  }

  StatusOr<std::optional<JobRecord>> select_one(const std::string& where,
                                                const std::vector<std::string>& args) {
    const std::string sql = std::string("SELECT ") + kColumns + " FROM jobs WHERE " + where;
    Stmt s(db, sql.c_str());
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    for (size_t i = 0; i < args.size(); ++i) s.bind(static_cast<int>(i + 1), args[i]);
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) return std::optional<JobRecord>();
    return std::optional<JobRecord>(read_row(s));
  }

  Status write_back(const JobRecord& before, const JobRecord& after) {
    Stmt s(db, kUpdateSql);
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    bind_row(s, after);
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    (void)row;
    if (before.state != after.state || before.attempt != after.attempt) {
      SCANRIG_RETURN_IF_ERROR(log_transition(after, before.state));
    }
    return absl::OkStatus();
  }

  Status log_transition(const JobRecord& job, JobState from) {
    Stmt s(db,
           "INSERT INTO transitions(job_id, attempt, from_state, to_state, at_ms, reason) "
           "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    s.bind(1, job.id.value());
    s.bind(2, static_cast<int64_t>(job.attempt));
    s.bind(3, static_cast<int64_t>(from));
    s.bind(4, static_cast<int64_t>(job.state));
    s.bind(5, job.updated_ms);
    s.bind(6, job.error_code.empty() ? std::string() : job.error_code + ": " + job.error_message);
    return s.step().status();
  }
};

SqliteJobStore::SqliteJobStore() : impl_(std::make_unique<Impl>()) {}
SqliteJobStore::~SqliteJobStore() = default;

Status SqliteJobStore::open(const std::string& path, bool read_only) {
  std::lock_guard lock(mutex_);
  if (impl_->db) return absl::FailedPreconditionError("job store already open");
  impl_->read_only = read_only;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  SCANRIG_RETURN_IF_ERROR(check_local_filesystem(dir.empty() ? "." : dir));
  if (!read_only) {
    const std::string lock_path = path + ".lock";
    impl_->lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (impl_->lock_fd < 0) {
      return absl::FailedPreconditionError("cannot create " + lock_path + ": " +
                                           std::strerror(errno));
    }
    if (flock(impl_->lock_fd, LOCK_EX | LOCK_NB) != 0) {
      return absl::FailedPreconditionError("another front end already uses " + path +
                                           " (its lock file is held); one writer per job database");
    }
  }
  const int flags = read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (sqlite3_open_v2(path.c_str(), &impl_->db, flags | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK) {
    const std::string msg = impl_->db ? sqlite3_errmsg(impl_->db) : "out of memory";
    return absl::FailedPreconditionError("cannot open job database " + path + ": " + msg);
  }
  sqlite3* db = impl_->db;
  sqlite3_busy_timeout(db, 5000);
  if (read_only) return absl::OkStatus();
  SCANRIG_RETURN_IF_ERROR(exec(db, "PRAGMA journal_mode=WAL"));
  SCANRIG_RETURN_IF_ERROR(exec(db, "PRAGMA synchronous=FULL"));
  // Self-test: refuse to run with weaker durability than docs/architecture.md promises.
  {
    Stmt s(db, "PRAGMA journal_mode");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row || s.text(0) != "wal") {
      return absl::FailedPreconditionError("job database " + path + ": journal_mode is not WAL (" +
                                           s.text(0) + ")");
    }
  }
  {
    Stmt s(db, "PRAGMA synchronous");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row || s.i64(0) != 2) {
      return absl::FailedPreconditionError("job database " + path + ": synchronous is not FULL");
    }
  }
  int64_t version = 0;
  {
    Stmt s(db, "PRAGMA user_version");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (row) version = s.i64(0);
  }
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError("job database " + path + " has schema version " +
                                         std::to_string(version) + ", newer than this build (" +
                                         std::to_string(kSchemaVersion) + ")");
  }
  return impl_->write_txn([&]() -> Status {
    // Forward-only: each step brings a file of the version before it up by one.
    if (version == 1) {
      SCANRIG_RETURN_IF_ERROR(
          exec(db, "ALTER TABLE jobs ADD COLUMN files_deleted_ms INTEGER NOT NULL DEFAULT 0"));
    }
    SCANRIG_RETURN_IF_ERROR(exec(db, kSchema));
    SCANRIG_RETURN_IF_ERROR(exec(db, kIndexesOfLaterVersions));
    return exec(db, ("PRAGMA user_version=" + std::to_string(kSchemaVersion)).c_str());
  });
}

StatusOr<InsertOutcome> SqliteJobStore::insert_job(const JobRecord& job) {
  std::lock_guard lock(mutex_);
  return impl_->write_txn([&]() -> StatusOr<InsertOutcome> {
    if (!job.idempotency_key.empty()) {
      SCANRIG_ASSIGN_OR_RETURN(auto existing,
                               impl_->select_one("tenant = ?1 AND idem_key = ?2",
                                                 {job.tenant.value(), job.idempotency_key}));
      if (existing) return InsertOutcome{std::move(*existing), false};
    }
    Stmt s(impl_->db, kInsertSql);
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    bind_row(s, job);
    SCANRIG_RETURN_IF_ERROR(s.step().status());
    SCANRIG_ASSIGN_OR_RETURN(auto stored, impl_->select_one("id = ?1", {job.id.value()}));
    if (!stored) return absl::InternalError("inserted job vanished");
    SCANRIG_RETURN_IF_ERROR(impl_->log_transition(*stored, JobState::kUnspecified));
    return InsertOutcome{std::move(*stored), true};
  });
}

StatusOr<std::optional<JobRecord>> SqliteJobStore::find_job(const JobId& id) {
  std::lock_guard lock(mutex_);
  return impl_->select_one("id = ?1", {id.value()});
}

StatusOr<std::optional<JobRecord>> SqliteJobStore::find_by_key(const TenantId& tenant,
                                                               const std::string& key) {
  std::lock_guard lock(mutex_);
  return impl_->select_one("tenant = ?1 AND idem_key = ?2", {tenant.value(), key});
}

StatusOr<std::vector<JobRecord>> SqliteJobStore::list_jobs(const ListQuery& query) {
  std::lock_guard lock(mutex_);
  std::string sql = std::string("SELECT ") + kColumns + " FROM jobs WHERE 1";
  if (query.tenant) sql += " AND tenant = ?1";
  if (query.state) sql += " AND state = ?2";
  if (query.before_seq > 0) sql += " AND seq < ?3";
  sql += " ORDER BY seq DESC LIMIT ?4";
  Stmt s(impl_->db, sql.c_str());
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  if (query.tenant) s.bind(1, query.tenant->value());
  if (query.state) s.bind(2, static_cast<int64_t>(*query.state));
  if (query.before_seq > 0) s.bind(3, query.before_seq);
  s.bind(4, static_cast<int64_t>(query.limit));
  return read_rows(s);
}

StatusOr<JobRecord> SqliteJobStore::update_job(const JobId& id, const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  return impl_->write_txn([&]() -> StatusOr<JobRecord> {
    SCANRIG_ASSIGN_OR_RETURN(auto job, impl_->select_one("id = ?1", {id.value()}));
    if (!job) return absl::NotFoundError("job " + id.value() + " not found");
    JobRecord updated = *job;
    SCANRIG_RETURN_IF_ERROR(mutate(updated));
    SCANRIG_RETURN_IF_ERROR(impl_->write_back(*job, updated));
    return updated;
  });
}

StatusOr<std::optional<JobRecord>> SqliteJobStore::claim_next(int64_t now_ms,
                                                              const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  return impl_->write_txn([&]() -> StatusOr<std::optional<JobRecord>> {
    SCANRIG_ASSIGN_OR_RETURN(
        auto job, impl_->select_one("state = 1 AND not_before_ms <= ?1 ORDER BY seq LIMIT 1",
                                    {std::to_string(now_ms)}));
    if (!job) return std::optional<JobRecord>();
    JobRecord updated = *job;
    SCANRIG_RETURN_IF_ERROR(mutate(updated));
    SCANRIG_RETURN_IF_ERROR(impl_->write_back(*job, updated));
    return std::optional<JobRecord>(std::move(updated));
  });
}

StatusOr<std::vector<JobRecord>> SqliteJobStore::rescue_expired(int64_t now_ms, int limit,
                                                                const JobMutation& mutate) {
  std::lock_guard lock(mutex_);
  // BEGIN IMMEDIATE makes this the only writer until it commits: the jobs read here are
  // still the expired attempts when they are written back.
  return impl_->write_txn([&]() -> StatusOr<std::vector<JobRecord>> {
    std::vector<JobRecord> expired;
    {
      const std::string sql = std::string("SELECT ") + kColumns +
                              " FROM jobs WHERE state = 2 AND lease_expires_ms < ?1 ORDER BY "
                              "lease_expires_ms LIMIT ?2";
      Stmt s(impl_->db, sql.c_str());
      SCANRIG_RETURN_IF_ERROR(s.prepared());
      s.bind(1, now_ms);
      s.bind(2, static_cast<int64_t>(limit));
      SCANRIG_ASSIGN_OR_RETURN(expired, read_rows(s));
    }
    std::vector<JobRecord> rescued;
    for (const JobRecord& job : expired) {
      JobRecord updated = job;
      SCANRIG_RETURN_IF_ERROR(mutate(updated));
      SCANRIG_RETURN_IF_ERROR(impl_->write_back(job, updated));
      rescued.push_back(std::move(updated));
    }
    return rescued;
  });
}

StatusOr<std::optional<int64_t>> SqliteJobStore::next_eligible_ms() {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db, "SELECT MIN(not_before_ms), COUNT(*) FROM jobs WHERE state = 1");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
  if (!row || s.i64(1) == 0) return std::optional<int64_t>();
  return std::optional<int64_t>(s.i64(0));
}

StatusOr<JobCounts> SqliteJobStore::job_counts(int64_t now_ms) {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db,
         "SELECT state, COUNT(*), SUM(CASE WHEN state = 1 AND not_before_ms <= ?1 THEN 1 ELSE 0 "
         "END) FROM jobs GROUP BY state");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, now_ms);
  JobCounts counts;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) break;
    counts.by_state[static_cast<JobState>(s.i64(0))] = s.i64(1);
    counts.eligible += s.i64(2);
  }
  return counts;
}

Status SqliteJobStore::put_attempt_artifact(const JobId& id, int attempt,
                                            const ArtifactRecord& artifact) {
  std::lock_guard lock(mutex_);
  return impl_->write_txn([&]() -> Status {
    Stmt s(impl_->db,
           "INSERT OR REPLACE INTO attempt_artifacts(job_id, attempt, name, size, digest) "
           "VALUES (?1, ?2, ?3, ?4, ?5)");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    s.bind(1, id.value());
    s.bind(2, static_cast<int64_t>(attempt));
    s.bind(3, artifact.name);
    s.bind(4, artifact.size);
    s.bind(5, artifact.digest.value());
    return s.step().status();
  });
}

StatusOr<std::vector<ArtifactRecord>> SqliteJobStore::attempt_artifacts(const JobId& id,
                                                                        int attempt) {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db,
         "SELECT name, size, digest FROM attempt_artifacts WHERE job_id = ?1 AND attempt = ?2 "
         "ORDER BY name");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, id.value());
  s.bind(2, static_cast<int64_t>(attempt));
  std::vector<ArtifactRecord> out;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) break;
    out.push_back({s.text(0), s.i64(1), BlobDigest(s.text(2))});
  }
  return out;
}

StatusOr<std::vector<TransitionRecord>> SqliteJobStore::transitions(const JobId& id) {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db,
         "SELECT attempt, from_state, to_state, at_ms, reason FROM transitions WHERE job_id = ?1 "
         "ORDER BY id");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, id.value());
  std::vector<TransitionRecord> out;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) break;
    out.push_back({id, static_cast<int>(s.i64(0)), static_cast<JobState>(s.i64(1)),
                   static_cast<JobState>(s.i64(2)), s.i64(3), s.text(4)});
  }
  return out;
}

StatusOr<std::vector<JobRecord>> SqliteJobStore::finished_jobs(const FinishedPage& page) {
  std::lock_guard lock(mutex_);
  const std::string sql = std::string("SELECT ") + kColumns +
                          " FROM jobs WHERE finished_ms > 0 AND finished_ms < ?1 AND "
                          "(finished_ms > ?2 OR (finished_ms = ?2 AND seq > ?3)) "
                          "ORDER BY finished_ms, seq LIMIT ?4";
  Stmt s(impl_->db, sql.c_str());
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, page.finished_before_ms);
  s.bind(2, page.after_finished_ms);
  s.bind(3, page.after_seq);
  s.bind(4, static_cast<int64_t>(page.limit));
  return read_rows(s);
}

Status SqliteJobStore::delete_job(const JobId& id) {
  std::lock_guard lock(mutex_);
  return impl_->write_txn([&]() -> Status {
    for (const char* sql : {"DELETE FROM attempt_artifacts WHERE job_id = ?1",
                            "DELETE FROM transitions WHERE job_id = ?1"}) {
      Stmt s(impl_->db, sql);
      SCANRIG_RETURN_IF_ERROR(s.prepared());
      s.bind(1, id.value());
      SCANRIG_RETURN_IF_ERROR(s.step().status());
    }
    Stmt s(impl_->db, "DELETE FROM jobs WHERE id = ?1");
    SCANRIG_RETURN_IF_ERROR(s.prepared());
    s.bind(1, id.value());
    SCANRIG_RETURN_IF_ERROR(s.step().status());
    if (sqlite3_changes(impl_->db) == 0)
      return absl::NotFoundError("job " + id.value() + " not found");
    return absl::OkStatus();
  });
}

// The blobs a job keeps: its scan, and the artifacts of its current attempt (those of an
// earlier, dead attempt are garbage; a completed job's artifacts are its last attempt's).
constexpr const char* kKeptBlobsSql =
    "SELECT scan_digest AS digest, scan_size AS size FROM jobs WHERE files_deleted_ms = 0 AND "
    "(?1 = '' OR tenant = ?1) "
    "UNION ALL SELECT a.digest, a.size FROM attempt_artifacts a JOIN jobs j ON a.job_id = j.id "
    "AND a.attempt = j.attempt WHERE j.files_deleted_ms = 0 AND (?1 = '' OR j.tenant = ?1)";

StatusOr<std::vector<BlobDigest>> SqliteJobStore::referenced_blobs() {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db, kKeptBlobsSql);
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, std::string());
  std::vector<BlobDigest> out;
  while (true) {
    SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
    if (!row) break;
    out.emplace_back(s.text(0));
  }
  return out;
}

StatusOr<int64_t> SqliteJobStore::tenant_bytes(const TenantId& tenant) {
  std::lock_guard lock(mutex_);
  const std::string sql = std::string("SELECT COALESCE(SUM(size), 0) FROM (") + kKeptBlobsSql + ")";
  Stmt s(impl_->db, sql.c_str());
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  s.bind(1, tenant.value());
  SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
  return row ? s.i64(0) : int64_t{0};
}

Status SqliteJobStore::ping() {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db, "SELECT 1");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  return s.step().status();
}

Status SqliteJobStore::check_integrity() {
  std::lock_guard lock(mutex_);
  Stmt s(impl_->db, "PRAGMA integrity_check");
  SCANRIG_RETURN_IF_ERROR(s.prepared());
  SCANRIG_ASSIGN_OR_RETURN(const bool row, s.step());
  if (!row || s.text(0) != "ok") {
    return absl::DataLossError("job database integrity_check: " + (row ? s.text(0) : ""));
  }
  return absl::OkStatus();
}

}  // namespace scanrig::service
