#include "store/sqlite_job_store.h"

#include "mocapnoise/api/timestamp.h"
#include "store/sqlite_statement.h"

namespace mocapnoise::server {

namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  room TEXT NOT NULL,
  request_id TEXT NOT NULL,
  request_hash TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN
    ('RECEIVING','QUEUED','RUNNING','SUCCEEDED','FAILED','CANCELLED')),
  attempt INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL,
  lease_owner TEXT,
  lease_expires_ms INTEGER NOT NULL DEFAULT 0,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  progress REAL NOT NULL DEFAULT 0,
  stage TEXT NOT NULL DEFAULT '',
  error_code TEXT NOT NULL DEFAULT '',
  error_message TEXT NOT NULL DEFAULT '',
  create_ms INTEGER NOT NULL,
  start_ms INTEGER NOT NULL DEFAULT 0,
  end_ms INTEGER NOT NULL DEFAULT 0,
  recording_path TEXT NOT NULL DEFAULT '',
  size_bytes INTEGER NOT NULL DEFAULT 0,
  meta BLOB NOT NULL,
  UNIQUE (room, request_id)
) STRICT;
CREATE INDEX IF NOT EXISTS jobs_queued ON jobs(id) WHERE state = 'QUEUED';
CREATE TABLE IF NOT EXISTS job_labels (
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  key TEXT NOT NULL, value TEXT NOT NULL,
  PRIMARY KEY (job_id, key)
) STRICT;
CREATE INDEX IF NOT EXISTS job_labels_kv ON job_labels(key, value);
CREATE TABLE IF NOT EXISTS results (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  result TEXT NOT NULL
) STRICT;
CREATE TABLE IF NOT EXISTS uploads (
  upload_id TEXT PRIMARY KEY,
  room TEXT NOT NULL,
  header BLOB NOT NULL,
  spool_path TEXT NOT NULL,
  create_ms INTEGER NOT NULL,
  job_id INTEGER NOT NULL DEFAULT 0
) STRICT;
)sql";

constexpr const char* kJobColumns =
    "id, room, request_id, request_hash, state, attempt, max_attempts, cancel_requested, "
    "progress, stage, error_code, error_message, create_ms, start_ms, end_ms, recording_path, "
    "size_bytes, meta";

}  // namespace

using Statement = SqliteStatement;

namespace {

// The writer connection. FULLMUTEX although mu_ serializes its users: it costs nothing here.
sqlite3* OpenWriter(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw StoreError("cannot open " + path + ": " + msg);
  }
  sqlite3_busy_timeout(db, 5000);
  return db;
}

}  // namespace

SqliteJobStore::SqliteJobStore(const std::string& path, int max_attempts, double lease_s)
    : db_(OpenWriter(path)),
      path_(path),
      max_attempts_(max_attempts),
      lease_ms_(static_cast<int64_t>(lease_s * 1000)) {
  // FULL: WAL with NORMAL can lose the last commits on power loss; "an accepted job is never
  // lost" needs the fsync at every commit (SQLite docs, "PRAGMA synchronous").
  Exec("PRAGMA journal_mode=WAL");
  Exec("PRAGMA synchronous=FULL");
  Exec("PRAGMA foreign_keys=ON");
  Exec(kSchema);
  Exec(kMonitorSchema);  // baselines and checks: added to an existing data dir as it opens
  MigrateChecks();
  reads_.Acquire();  // fails here, at start, if the database cannot be read
}

SqliteJobStore::~SqliteJobStore() = default;

void SqliteJobStore::Exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_.get(), sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw StoreError("sqlite (" + path_ + "): " + msg);
  }
}

void SqliteJobStore::LoadLabels(SqliteConnection& db, JobRecord& job) {
  Statement s(db, "SELECT key, value FROM job_labels WHERE job_id = ?");
  s.Bind(1, job.id);
  while (s.Step()) job.labels[s.Text(0)] = s.Text(1);
}

std::optional<JobRecord> SqliteJobStore::GetJobLocked(SqliteConnection& db, int64_t id) {
  std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?";
  Statement s(db, sql.c_str());
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  JobRecord j = s.Job();
  LoadLabels(db, j);
  LoadCheck(db, j);
  return j;
}

CreateOutcome SqliteJobStore::CreateJob(const NewJob& nj) {
  std::lock_guard lock(mu_);
  const JobRecord& in = nj.job;
  Exec("BEGIN IMMEDIATE");
  try {
    {
      Statement find(db_, "SELECT id, request_hash FROM jobs WHERE room = ? AND request_id = ?");
      find.Bind(1, in.room).Bind(2, in.request_id);
      if (find.Step()) {
        int64_t id = find.Int(0);
        bool same = find.Text(1) == in.request_hash;
        Exec("COMMIT");
        return {*GetJobLocked(db_, id), false, !same};
      }
    }
    Statement ins(db_,
                  "INSERT INTO jobs (room, request_id, request_hash, state, max_attempts, "
                  "create_ms, recording_path, size_bytes, meta) VALUES (?,?,?,?,?,?,?,?,?)");
    ins.Bind(1, in.room)
        .Bind(2, in.request_id)
        .Bind(3, in.request_hash)
        .Bind(4, std::string(JobStateName(in.state)))
        .Bind(5, static_cast<int64_t>(max_attempts_))
        .Bind(6, api::NowUnixMs())
        .Bind(7, in.recording_path)
        .Bind(8, static_cast<int64_t>(in.size_bytes))
        .BindBlob(9, in.meta);
    ins.Step();
    int64_t id = sqlite3_last_insert_rowid(db_.get());
    for (const auto& [k, v] : in.labels) {
      Statement l(db_, "INSERT INTO job_labels (job_id, key, value) VALUES (?,?,?)");
      l.Bind(1, id).Bind(2, k).Bind(3, v);
      l.Step();
    }
    if (!nj.link_upload_id.empty()) {
      Statement u(db_, "UPDATE uploads SET job_id = ? WHERE upload_id = ?");
      u.Bind(1, id).Bind(2, nj.link_upload_id);
      u.Step();
    }
    Exec("COMMIT");
    return {*GetJobLocked(db_, id), true, false};
  } catch (...) {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

std::optional<JobRecord> SqliteJobStore::GetJob(int64_t id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  return GetJobLocked(read.get(), id);
}

std::optional<JobRecord> SqliteJobStore::FindByRequest(const std::string& room,
                                                       const std::string& request_id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), "SELECT id FROM jobs WHERE room = ? AND request_id = ?");
  s.Bind(1, room).Bind(2, request_id);
  if (!s.Step()) return std::nullopt;
  return GetJobLocked(read.get(), s.Int(0));
}

std::vector<JobRecord> SqliteJobStore::ListJobs(const JobFilter& f, int64_t before_id, int limit) {
  SqliteReadPool::Connection read = reads_.Acquire();
  std::string sql = std::string("SELECT ") + kJobColumns +
                    " FROM jobs WHERE (?1 = '' OR room = ?1) AND (?2 = '' OR state = ?2)"
                    " AND (?3 = 0 OR id < ?3) AND (?4 = '' OR EXISTS (SELECT 1 FROM job_labels"
                    " WHERE job_id = jobs.id AND key = ?4 AND value = ?5))"
                    " ORDER BY id DESC LIMIT ?6";
  Statement s(read.get(), sql.c_str());
  s.Bind(1, f.room)
      .Bind(2, std::string(f.state ? JobStateName(*f.state) : ""))
      .Bind(3, before_id)
      .Bind(4, f.label_key)
      .Bind(5, f.label_value)
      .Bind(6, static_cast<int64_t>(limit));
  std::vector<JobRecord> out;
  while (s.Step()) out.push_back(s.Job());
  for (JobRecord& j : out) LoadLabels(read.get(), j), LoadCheck(read.get(), j);
  return out;
}

int64_t SqliteJobStore::CountJobs(const JobFilter& f) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(),
              "SELECT count(*) FROM jobs WHERE (?1 = '' OR room = ?1) AND (?2 = '' OR state = ?2)"
              " AND (?3 = '' OR EXISTS (SELECT 1 FROM job_labels WHERE job_id = jobs.id"
              " AND key = ?3 AND value = ?4))");
  s.Bind(1, f.room)
      .Bind(2, std::string(f.state ? JobStateName(*f.state) : ""))
      .Bind(3, f.label_key)
      .Bind(4, f.label_value);
  return s.Step() ? s.Int(0) : 0;
}

std::optional<JobRecord> SqliteJobStore::ClaimNext(const std::string& worker) {
  std::lock_guard lock(mu_);
  // One writer connection, so the subquery and the update cannot interleave with another claim.
  Statement s(db_,
              "UPDATE jobs SET state = 'RUNNING', attempt = attempt + 1, lease_owner = ?, "
              "lease_expires_ms = ?, start_ms = ?, progress = 0, stage = 'starting' WHERE id = "
              "(SELECT id FROM jobs WHERE state = 'QUEUED' ORDER BY id LIMIT 1) RETURNING id");
  int64_t now = api::NowUnixMs();
  s.Bind(1, worker).Bind(2, now + lease_ms_).Bind(3, now);
  if (!s.Step()) return std::nullopt;
  int64_t id = s.Int(0);
  while (s.Step()) {
  }
  return GetJobLocked(db_, id);
}

JobStore::Lease SqliteJobStore::Heartbeat(int64_t id, int attempt, double fraction,
                                          const std::string& stage) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET progress = ?, stage = ?, lease_expires_ms = ? WHERE id = ? AND "
              "attempt = ? AND state = 'RUNNING' RETURNING cancel_requested");
  s.Bind(1, fraction)
      .Bind(2, stage)
      .Bind(3, api::NowUnixMs() + lease_ms_)
      .Bind(4, id)
      .Bind(5, static_cast<int64_t>(attempt));
  Lease lease;
  if (s.Step()) {
    lease.owned = true;
    lease.cancel_requested = s.Int(0) != 0;
    while (s.Step()) {
    }
  }
  return lease;
}

int SqliteJobStore::RescueExpired() {
  std::lock_guard lock(mu_);
  const int64_t now = api::NowUnixMs();
  Exec("BEGIN IMMEDIATE");
  try {
    Statement fail(db_,
                   "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = ?1, "
                   "error_message = 'the worker running it stopped answering ' || attempt || "
                   "' times; not retried again (poison-job limit)', lease_owner = NULL "
                   "WHERE state = 'RUNNING' AND lease_expires_ms < ?1 AND attempt >= max_attempts");
    fail.Bind(1, now);
    fail.Step();
    Statement requeue(db_,
                      "UPDATE jobs SET state = 'QUEUED', lease_owner = NULL, progress = 0, "
                      "stage = 'requeued: lease expired' WHERE state = 'RUNNING' AND "
                      "lease_expires_ms < ?1");
    requeue.Bind(1, now);
    requeue.Step();
    int n = requeue.Changes();
    Exec("COMMIT");
    return n;
  } catch (...) {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

bool SqliteJobStore::Complete(int64_t id, int attempt, const std::string& result_json) {
  return CompleteWith(id, attempt, result_json, nullptr);
}

bool SqliteJobStore::CompleteChecked(int64_t id, int attempt, const std::string& result_json,
                                     const CheckRecord& check) {
  return CompleteWith(id, attempt, result_json, &check);
}

bool SqliteJobStore::CompleteWith(int64_t id, int attempt, const std::string& result_json,
                                  const CheckRecord* check) {
  std::lock_guard lock(mu_);
  Exec("BEGIN IMMEDIATE");
  try {
    Statement s(db_,
                "UPDATE jobs SET state = 'SUCCEEDED', progress = 1, stage = 'done', end_ms = ?, "
                "lease_owner = NULL WHERE id = ? AND attempt = ? AND state = 'RUNNING'");
    s.Bind(1, api::NowUnixMs()).Bind(2, id).Bind(3, static_cast<int64_t>(attempt));
    s.Step();
    if (s.Changes() != 1) {
      Exec("ROLLBACK");
      return false;
    }
    Statement r(db_, "INSERT INTO results (job_id, result) VALUES (?, ?)");
    r.Bind(1, id).Bind(2, result_json);
    r.Step();
    if (check) InsertCheck(id, *check);
    Exec("COMMIT");
    return true;
  } catch (...) {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

bool SqliteJobStore::Fail(int64_t id, int attempt, const std::string& code,
                          const std::string& message) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET state = 'FAILED', error_code = ?, error_message = ?, end_ms = ?, "
              "lease_owner = NULL WHERE id = ? AND attempt = ? AND state = 'RUNNING'");
  s.Bind(1, code)
      .Bind(2, message)
      .Bind(3, api::NowUnixMs())
      .Bind(4, id)
      .Bind(5, static_cast<int64_t>(attempt));
  s.Step();
  return s.Changes() == 1;
}

bool SqliteJobStore::Requeue(int64_t id, int attempt) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET state = 'QUEUED', attempt = attempt - 1, lease_owner = NULL, "
              "progress = 0, stage = 'requeued' WHERE id = ? AND attempt = ? AND "
              "state = 'RUNNING'");
  s.Bind(1, id).Bind(2, static_cast<int64_t>(attempt));
  s.Step();
  return s.Changes() == 1;
}

bool SqliteJobStore::MarkCancelled(int64_t id, int attempt) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET state = 'CANCELLED', end_ms = ?, lease_owner = NULL, "
              "stage = 'cancelled' WHERE id = ? AND attempt = ? AND state = 'RUNNING'");
  s.Bind(1, api::NowUnixMs()).Bind(2, id).Bind(3, static_cast<int64_t>(attempt));
  s.Step();
  return s.Changes() == 1;
}

std::optional<JobRecord> SqliteJobStore::RequestCancel(int64_t id, const std::string& reason) {
  std::lock_guard lock(mu_);
  {
    Statement s(db_,
                "UPDATE jobs SET state = 'CANCELLED', end_ms = ?, stage = ?, "
                "cancel_requested = 1 WHERE id = ? AND state IN ('QUEUED', 'RECEIVING')");
    s.Bind(1, api::NowUnixMs()).Bind(2, CancelledStage(reason)).Bind(3, id);
    s.Step();
  }
  {
    Statement s(db_, "UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND state = 'RUNNING'");
    s.Bind(1, id);
    s.Step();
  }
  return GetJobLocked(db_, id);
}

bool SqliteJobStore::CancelReceiving(int64_t id, const std::string& reason,
                                     const std::string& meta) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET end_ms = CASE state WHEN 'RECEIVING' THEN ?1 ELSE end_ms END, "
              "stage = CASE state WHEN 'RECEIVING' THEN ?2 ELSE stage END, state = 'CANCELLED', "
              "cancel_requested = 1, meta = ?3 WHERE id = ?4 AND state IN ('RECEIVING', "
              "'CANCELLED')");
  s.Bind(1, api::NowUnixMs()).Bind(2, CancelledStage(reason)).BindBlob(3, meta).Bind(4, id);
  s.Step();
  return s.Changes() == 1;
}

bool SqliteJobStore::NoteReceived(int64_t id, const std::string& meta) {
  std::lock_guard lock(mu_);
  Statement s(db_, "UPDATE jobs SET meta = ? WHERE id = ? AND state = 'RECEIVING'");
  s.BindBlob(1, meta).Bind(2, id);
  s.Step();
  return s.Changes() == 1;
}

bool SqliteJobStore::FailReceiving(int64_t id, const std::string& message,
                                   const std::string& meta) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = ?, "
              "error_message = ?, meta = ? WHERE id = ? AND state = 'RECEIVING'");
  s.Bind(1, api::NowUnixMs()).Bind(2, message).BindBlob(3, meta).Bind(4, id);
  s.Step();
  return s.Changes() == 1;
}

bool SqliteJobStore::FinishReceiving(int64_t id, const std::string& recording_path,
                                     uint64_t size_bytes, const std::string& meta) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "UPDATE jobs SET state = 'QUEUED', recording_path = ?, size_bytes = ?, meta = ? "
              "WHERE id = ? AND state = 'RECEIVING'");
  s.Bind(1, recording_path).Bind(2, static_cast<int64_t>(size_bytes)).BindBlob(3, meta).Bind(4, id);
  s.Step();
  return s.Changes() == 1;
}

std::optional<std::string> SqliteJobStore::GetResult(int64_t id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), "SELECT result FROM results WHERE job_id = ?");
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  return s.Text(0);
}

std::map<std::string, int64_t> SqliteJobStore::CountByState(const std::string& room) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(),
              "SELECT state, count(*) FROM jobs WHERE ?1 = '' OR room = ?1 GROUP BY state");
  s.Bind(1, room);
  std::map<std::string, int64_t> out;
  while (s.Step()) out[s.Text(0)] = s.Int(1);
  return out;
}

std::map<std::string, std::map<std::string, int64_t>> SqliteJobStore::CountByRoom() {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), "SELECT room, state, count(*) FROM jobs GROUP BY room, state");
  std::map<std::string, std::map<std::string, int64_t>> out;
  while (s.Step()) out[s.Text(0)][s.Text(1)] = s.Int(2);
  return out;
}

int64_t SqliteJobStore::QueuedCount() {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), "SELECT count(*) FROM jobs WHERE state = 'QUEUED'");
  s.Step();
  return s.Int(0);
}

int SqliteJobStore::RecoverInterrupted(const std::function<bool(int64_t)>& suspects) {
  std::lock_guard lock(mu_);
  Exec("BEGIN IMMEDIATE");
  try {
    std::vector<int64_t> innocent;
    {
      Statement running(db_, "SELECT id FROM jobs WHERE state = 'RUNNING'");
      while (running.Step()) {
        if (!suspects(running.Int(0))) innocent.push_back(running.Int(0));
      }
    }
    for (int64_t id : innocent) {  // the stop was not this job's fault: the attempt is not spent
      Statement back(db_, "UPDATE jobs SET attempt = attempt - 1 WHERE id = ? AND attempt > 0");
      back.Bind(1, id);
      back.Step();
    }
    Statement fail(db_,
                   "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = ?1, "
                   "error_message = 'the server stopped during the analysis ' || attempt || "
                   "' times; not retried again (poison-job limit)', lease_owner = NULL "
                   "WHERE state = 'RUNNING' AND attempt >= max_attempts");
    fail.Bind(1, api::NowUnixMs());
    fail.Step();
    Statement lost(db_,
                   "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = ?1, "
                   "error_message = 'the server stopped while the samples were streamed; "
                   "stream them again' WHERE state = 'RECEIVING'");
    lost.Bind(1, api::NowUnixMs());
    lost.Step();
    Statement requeue(db_,
                      "UPDATE jobs SET state = 'QUEUED', lease_owner = NULL, progress = 0, "
                      "stage = 'requeued after restart' WHERE state = 'RUNNING'");
    requeue.Step();
    int n = requeue.Changes();
    Exec("COMMIT");
    return n;
  } catch (...) {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

void SqliteJobStore::PutUpload(const UploadRecord& u) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "INSERT INTO uploads (upload_id, room, header, spool_path, create_ms) "
              "VALUES (?,?,?,?,?) ON CONFLICT (upload_id) DO NOTHING");
  s.Bind(1, u.upload_id)
      .Bind(2, u.room)
      .BindBlob(3, u.header)
      .Bind(4, u.spool_path)
      .Bind(5, api::NowUnixMs());
  s.Step();
}

std::optional<UploadRecord> SqliteJobStore::GetUpload(const std::string& upload_id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(),
              "SELECT upload_id, room, header, spool_path, create_ms, job_id FROM uploads "
              "WHERE upload_id = ?");
  s.Bind(1, upload_id);
  if (!s.Step()) return std::nullopt;
  return s.Upload();
}

void SqliteJobStore::DeleteUpload(const std::string& upload_id) {
  std::lock_guard lock(mu_);
  Statement s(db_, "DELETE FROM uploads WHERE upload_id = ?");
  s.Bind(1, upload_id);
  s.Step();
}

std::vector<UploadRecord> SqliteJobStore::ListUploads() {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(),
              "SELECT upload_id, room, header, spool_path, create_ms, job_id FROM uploads");
  std::vector<UploadRecord> out;
  while (s.Step()) out.push_back(s.Upload());
  return out;
}

std::vector<std::string> SqliteJobStore::RecordingPaths() {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), "SELECT recording_path FROM jobs WHERE recording_path != ''");
  std::vector<std::string> out;
  while (s.Step()) out.push_back(s.Text(0));
  return out;
}

}  // namespace mocapnoise::server
