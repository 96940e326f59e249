// PgJobStore: room baselines and job checks (job_store.h), schema migrations 2 and 3.

#include <functional>
#include <sstream>

#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/timestamp.h"
#include "store/pg_with.h"

namespace mocapnoise::server {

namespace {

constexpr const char* kBaselineColumns =
    "id, room, name, member_ids, selection, body_hex, create_ms";
constexpr const char* kCheckColumns =
    "job_id, baseline_id, verdict, body_hex, create_ms, recording_sha256";

BaselineRecord RowToBaseline(const pqxx::row& r) {
  BaselineRecord b;
  b.id = r[0].as<int64_t>();
  b.room = r[1].as<std::string>();
  b.name = r[2].as<std::string>();
  // member_ids: "3,4,9".
  std::istringstream ids(r[3].as<std::string>());
  for (std::string id; std::getline(ids, id, ',');) {
    if (!id.empty()) b.member_ids.push_back(std::stoll(id));
  }
  b.selection = r[4].as<std::string>();
  b.body = api::HexDecode(r[5].as<std::string>());
  b.create_ms = r[6].as<int64_t>();
  return b;
}

CheckRecord RowToCheck(const pqxx::row& r) {
  return {r[0].as<int64_t>(),
          r[1].as<int64_t>(),
          r[2].as<std::string>(),
          api::HexDecode(r[3].as<std::string>()),
          r[4].as<int64_t>(),
          r[5].is_null() ? std::string() : r[5].as<std::string>()};  // NULL: not yet filled
}

std::string JoinIds(const std::vector<int64_t>& ids) {
  std::string out;
  for (size_t k = 0; k < ids.size(); ++k) out += (k ? "," : "") + std::to_string(ids[k]);
  return out;
}

}  // namespace

const char* const kPgMonitorMigration = R"sql(
CREATE TABLE baselines (
  id BIGSERIAL PRIMARY KEY,
  room TEXT NOT NULL,
  name TEXT NOT NULL,
  member_ids TEXT NOT NULL,
  selection TEXT NOT NULL,
  body_hex TEXT NOT NULL,
  create_ms BIGINT NOT NULL,
  UNIQUE (room, name));
CREATE TABLE job_checks (
  seq BIGSERIAL PRIMARY KEY,
  job_id BIGINT NOT NULL UNIQUE REFERENCES jobs(id),
  baseline_id BIGINT NOT NULL,
  verdict TEXT NOT NULL CHECK (verdict IN ('ok','warn','alert','not_checked')),
  body_hex TEXT NOT NULL,
  create_ms BIGINT NOT NULL);
CREATE INDEX job_checks_baseline ON job_checks (baseline_id, seq);
)sql";

// The repeat lookup's index (FirstCheckOfRecording); the checks stored before it are NULL
// until FillCheckDigests.
const char* const kPgCheckDigestMigration = R"sql(
ALTER TABLE job_checks ADD COLUMN recording_sha256 TEXT;
CREATE INDEX job_checks_recording ON job_checks (baseline_id, recording_sha256, seq);
)sql";

std::string PgCheckOfJobSql() {
  return std::string("SELECT ") + kCheckColumns + " FROM job_checks WHERE job_id = $1";
}

void LoadChecks(pqxx::transaction_base& t, const std::vector<JobRecord*>& jobs) {
  for (JobRecord* j : jobs) {
    auto r = t.exec_prepared("check_of_job", j->id);
    if (!r.empty()) j->check = RowToCheck(r[0]);
  }
}

void InsertCheck(pqxx::transaction_base& t, int64_t job_id, const CheckRecord& check) {
  t.exec_params(
      "INSERT INTO job_checks (job_id, baseline_id, verdict, body_hex, create_ms, "
      "recording_sha256) VALUES ($1, $2, $3, $4, $5, $6)",
      job_id, check.baseline_id, check.verdict, api::HexEncode(check.body), api::NowUnixMs(),
      check.recording_sha256);
}

std::optional<BaselineRecord> PgJobStore::CreateBaseline(const BaselineRecord& b) {
  return With([&](pqxx::work& t) -> std::optional<BaselineRecord> {
    auto r = t.exec_params(
        "INSERT INTO baselines (room, name, member_ids, selection, body_hex, create_ms) "
        "VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (room, name) DO NOTHING "
        "RETURNING id, create_ms",
        b.room, b.name, JoinIds(b.member_ids), b.selection, api::HexEncode(b.body),
        api::NowUnixMs());
    if (r.empty()) return std::nullopt;
    BaselineRecord out = b;
    out.id = r[0][0].as<int64_t>();
    out.create_ms = r[0][1].as<int64_t>();
    return out;
  });
}

std::optional<BaselineRecord> PgJobStore::GetBaseline(const std::string& room,
                                                      const std::string& name) {
  return With([&](pqxx::work& t) -> std::optional<BaselineRecord> {
    auto r = t.exec_params(
        std::string("SELECT ") + kBaselineColumns + " FROM baselines WHERE room = $1 AND name = $2",
        room, name);
    if (r.empty()) return std::nullopt;
    return RowToBaseline(r[0]);
  });
}

std::vector<BaselineRecord> PgJobStore::ListBaselines(const std::string& room) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(std::string("SELECT ") + kBaselineColumns +
                               " FROM baselines WHERE $1 = '' OR room = $1 ORDER BY id DESC",
                           room);
    std::vector<BaselineRecord> out;
    for (const auto& row : r) out.push_back(RowToBaseline(row));
    return out;
  });
}

bool PgJobStore::DeleteBaseline(const std::string& room, const std::string& name) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params("DELETE FROM baselines WHERE room = $1 AND name = $2 RETURNING id", room,
                           name);
    return !r.empty();
  });
}

std::vector<CheckRecord> PgJobStore::ListChecks(int64_t baseline_id) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(std::string("SELECT ") + kCheckColumns +
                               " FROM job_checks WHERE baseline_id = $1 ORDER BY seq",
                           baseline_id);
    std::vector<CheckRecord> out;
    for (const auto& row : r) out.push_back(RowToCheck(row));
    return out;
  });
}

std::optional<CheckRecord> PgJobStore::LatestCheck(int64_t baseline_id, int64_t except_job_id) {
  return With([&](pqxx::work& t) -> std::optional<CheckRecord> {
    // The (baseline_id, seq) index read backwards.
    auto r = t.exec_params(std::string("SELECT ") + kCheckColumns +
                               " FROM job_checks WHERE baseline_id = $1 AND verdict <> "
                               "'not_checked' AND job_id <> $2 ORDER BY seq DESC LIMIT 1",
                           baseline_id, except_job_id);
    if (r.empty()) return std::nullopt;
    return RowToCheck(r[0]);
  });
}

std::optional<CheckRecord> PgJobStore::FirstCheckOfRecording(int64_t baseline_id,
                                                             const std::string& recording_sha256,
                                                             int64_t except_job_id) {
  if (recording_sha256.empty()) return std::nullopt;
  return With([&](pqxx::work& t) -> std::optional<CheckRecord> {
    // The (baseline_id, recording_sha256, seq) index read forwards.
    auto r = t.exec_params(std::string("SELECT ") + kCheckColumns +
                               " FROM job_checks WHERE baseline_id = $1 AND recording_sha256 = "
                               "$2 AND verdict <> 'not_checked' AND job_id <> $3 ORDER BY seq "
                               "LIMIT 1",
                           baseline_id, recording_sha256, except_job_id);
    if (r.empty()) return std::nullopt;
    return RowToCheck(r[0]);
  });
}

int PgJobStore::FillCheckDigests(const std::function<std::string(const CheckRecord&)>& digest_of) {
  return With([&](pqxx::work& t) {
    // FOR UPDATE: replicas starting together fill each row once.
    auto r = t.exec(std::string("SELECT ") + kCheckColumns +
                    " FROM job_checks WHERE recording_sha256 IS NULL FOR UPDATE");
    for (const auto& row : r) {
      const CheckRecord c = RowToCheck(row);
      t.exec_params("UPDATE job_checks SET recording_sha256 = $1 WHERE job_id = $2", digest_of(c),
                    c.job_id);
    }
    return static_cast<int>(r.size());
  });
}

}  // namespace mocapnoise::server
