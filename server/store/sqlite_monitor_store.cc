// SqliteJobStore: room baselines and job checks (job_store.h). Their tables are created with
// IF NOT EXISTS as the store opens, so a data dir made before them gains them unchanged; one
// made before job_checks had recording_sha256 gains the column (NULL until FillCheckDigests).

#include <functional>
#include <sstream>
#include <vector>

#include "mocapnoise/api/timestamp.h"
#include "store/sqlite_job_store.h"
#include "store/sqlite_statement.h"

namespace mocapnoise::server {

namespace {

using Statement = SqliteStatement;

constexpr const char* kBaselineColumns = "id, room, name, member_ids, selection, body, create_ms";

// Member ids as "3,4,9": one column, read and written only here.
std::string JoinIds(const std::vector<int64_t>& ids) {
  std::string out;
  for (int64_t id : ids) out += (out.empty() ? "" : ",") + std::to_string(id);
  return out;
}

std::vector<int64_t> SplitIds(const std::string& text) {
  std::vector<int64_t> out;
  std::istringstream in(text);
  for (std::string part; std::getline(in, part, ',');) {
    if (!part.empty()) out.push_back(std::stoll(part));
  }
  return out;
}

BaselineRecord RowToBaseline(const Statement& s) {
  BaselineRecord b;
  b.id = s.Int(0);
  b.room = s.Text(1);
  b.name = s.Text(2);
  b.member_ids = SplitIds(s.Text(3));
  b.selection = s.Text(4);
  b.body = s.Text(5);
  b.create_ms = s.Int(6);
  return b;
}

constexpr const char* kCheckColumns =
    "job_id, baseline_id, verdict, body, create_ms, recording_sha256";

// Columns kCheckColumns.
CheckRecord RowToCheck(const Statement& s) {
  return {s.Int(0), s.Int(1), s.Text(2), s.Text(3), s.Int(4), s.Text(5)};
}

std::string SelectChecks(const char* where) {
  return std::string("SELECT ") + kCheckColumns + " FROM job_checks " + where;
}

}  // namespace

const char* const SqliteJobStore::kMonitorSchema = R"sql(
CREATE TABLE IF NOT EXISTS baselines (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  room TEXT NOT NULL,
  name TEXT NOT NULL,
  member_ids TEXT NOT NULL,
  selection TEXT NOT NULL,
  body BLOB NOT NULL,
  create_ms INTEGER NOT NULL,
  UNIQUE (room, name)
) STRICT;
CREATE TABLE IF NOT EXISTS job_checks (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id INTEGER NOT NULL UNIQUE REFERENCES jobs(id),
  baseline_id INTEGER NOT NULL,
  verdict TEXT NOT NULL CHECK (verdict IN ('ok','warn','alert','not_checked')),
  body BLOB NOT NULL,
  create_ms INTEGER NOT NULL,
  recording_sha256 TEXT
) STRICT;
CREATE INDEX IF NOT EXISTS job_checks_baseline ON job_checks(baseline_id, seq);
)sql";

// After kMonitorSchema: the repeat lookup's index (FirstCheckOfRecording), on a column a data
// dir from before it lacks.
void SqliteJobStore::MigrateChecks() {
  bool has_digest = false;
  {
    Statement s(db_,
                "SELECT 1 FROM pragma_table_info('job_checks') WHERE name = 'recording_sha256'");
    has_digest = s.Step();
  }
  if (!has_digest) Exec("ALTER TABLE job_checks ADD COLUMN recording_sha256 TEXT");
  Exec(
      "CREATE INDEX IF NOT EXISTS job_checks_recording "
      "ON job_checks(baseline_id, recording_sha256, seq)");
}

void SqliteJobStore::LoadCheck(SqliteConnection& db, JobRecord& job) {
  Statement s(db, SelectChecks("WHERE job_id = ?").c_str());
  s.Bind(1, job.id);
  if (s.Step()) job.check = RowToCheck(s);
}

void SqliteJobStore::InsertCheck(int64_t job_id, const CheckRecord& check) {
  Statement s(db_,
              "INSERT INTO job_checks (job_id, baseline_id, verdict, body, create_ms, "
              "recording_sha256) VALUES (?,?,?,?,?,?)");
  s.Bind(1, job_id)
      .Bind(2, check.baseline_id)
      .Bind(3, check.verdict)
      .BindBlob(4, check.body)
      .Bind(5, api::NowUnixMs())
      .Bind(6, check.recording_sha256);
  s.Step();
}

std::optional<BaselineRecord> SqliteJobStore::CreateBaseline(const BaselineRecord& b) {
  std::lock_guard lock(mu_);
  Statement s(db_,
              "INSERT INTO baselines (room, name, member_ids, selection, body, create_ms) "
              "VALUES (?,?,?,?,?,?) ON CONFLICT (room, name) DO NOTHING RETURNING id, create_ms");
  s.Bind(1, b.room)
      .Bind(2, b.name)
      .Bind(3, JoinIds(b.member_ids))
      .Bind(4, b.selection)
      .BindBlob(5, b.body)
      .Bind(6, api::NowUnixMs());
  if (!s.Step()) return std::nullopt;
  BaselineRecord out = b;
  out.id = s.Int(0);
  out.create_ms = s.Int(1);
  while (s.Step()) {
  }
  return out;
}

std::optional<BaselineRecord> SqliteJobStore::GetBaseline(const std::string& room,
                                                          const std::string& name) {
  SqliteReadPool::Connection read = reads_.Acquire();
  const std::string sql =
      std::string("SELECT ") + kBaselineColumns + " FROM baselines WHERE room = ? AND name = ?";
  Statement s(read.get(), sql.c_str());
  s.Bind(1, room).Bind(2, name);
  if (!s.Step()) return std::nullopt;
  return RowToBaseline(s);
}

std::vector<BaselineRecord> SqliteJobStore::ListBaselines(const std::string& room) {
  SqliteReadPool::Connection read = reads_.Acquire();
  const std::string sql = std::string("SELECT ") + kBaselineColumns +
                          " FROM baselines WHERE ?1 = '' OR room = ?1 ORDER BY id DESC";
  Statement s(read.get(), sql.c_str());
  s.Bind(1, room);
  std::vector<BaselineRecord> out;
  while (s.Step()) out.push_back(RowToBaseline(s));
  return out;
}

bool SqliteJobStore::DeleteBaseline(const std::string& room, const std::string& name) {
  std::lock_guard lock(mu_);
  Statement s(db_, "DELETE FROM baselines WHERE room = ? AND name = ?");
  s.Bind(1, room).Bind(2, name);
  s.Step();
  return s.Changes() == 1;
}

std::vector<CheckRecord> SqliteJobStore::ListChecks(int64_t baseline_id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  Statement s(read.get(), SelectChecks("WHERE baseline_id = ? ORDER BY seq").c_str());
  s.Bind(1, baseline_id);
  std::vector<CheckRecord> out;
  while (s.Step()) out.push_back(RowToCheck(s));
  return out;
}

std::optional<CheckRecord> SqliteJobStore::LatestCheck(int64_t baseline_id, int64_t except_job_id) {
  SqliteReadPool::Connection read = reads_.Acquire();
  // Walks the (baseline_id, seq) index backwards: the not_checked ones in between are few.
  Statement s(read.get(), SelectChecks("WHERE baseline_id = ? AND verdict <> 'not_checked' AND "
                                       "job_id <> ? ORDER BY seq DESC LIMIT 1")
                              .c_str());
  s.Bind(1, baseline_id);
  s.Bind(2, except_job_id);
  if (!s.Step()) return std::nullopt;
  return RowToCheck(s);
}

std::optional<CheckRecord> SqliteJobStore::FirstCheckOfRecording(
    int64_t baseline_id, const std::string& recording_sha256, int64_t except_job_id) {
  if (recording_sha256.empty()) return std::nullopt;
  SqliteReadPool::Connection read = reads_.Acquire();
  // The (baseline_id, recording_sha256, seq) index read forwards: a recording is checked a
  // few times at most.
  Statement s(read.get(),
              SelectChecks("WHERE baseline_id = ? AND recording_sha256 = ? AND verdict <> "
                           "'not_checked' AND job_id <> ? ORDER BY seq LIMIT 1")
                  .c_str());
  s.Bind(1, baseline_id).Bind(2, recording_sha256).Bind(3, except_job_id);
  if (!s.Step()) return std::nullopt;
  return RowToCheck(s);
}

int SqliteJobStore::FillCheckDigests(
    const std::function<std::string(const CheckRecord&)>& digest_of) {
  std::lock_guard lock(mu_);
  std::vector<CheckRecord> missing;
  {
    Statement s(db_, SelectChecks("WHERE recording_sha256 IS NULL").c_str());
    while (s.Step()) missing.push_back(RowToCheck(s));
  }
  if (missing.empty()) return 0;
  Exec("BEGIN IMMEDIATE");
  try {
    for (const CheckRecord& c : missing) {
      Statement u(db_, "UPDATE job_checks SET recording_sha256 = ? WHERE job_id = ?");
      u.Bind(1, digest_of(c)).Bind(2, c.job_id);
      u.Step();
    }
    Exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  return static_cast<int>(missing.size());
}

}  // namespace mocapnoise::server
