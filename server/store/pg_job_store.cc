#include "store/pg_job_store.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <pqxx/pqxx>
#include <set>

#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/timestamp.h"
#include "store/pg_with.h"

namespace mocapnoise::server {

namespace {

// Binary fields (serialized protobuf) travel as hex text: portable across libpqxx versions.

constexpr const char* kJobColumns =
    "id, room, request_id, request_hash, state, attempt, max_attempts, cancel_requested, "
    "progress, stage, error_code, error_message, create_ms, start_ms, end_ms, recording_path, "
    "size_bytes, meta_hex";

JobRecord RowToJob(const pqxx::row& r) {
  JobRecord j;
  j.id = r[0].as<int64_t>();
  j.room = r[1].as<std::string>();
  j.request_id = r[2].as<std::string>();
  j.request_hash = r[3].as<std::string>();
  j.state = ParseJobState(r[4].as<std::string>()).value_or(JobState::kFailed);
  j.attempt = r[5].as<int>();
  j.max_attempts = r[6].as<int>();
  j.cancel_requested = r[7].as<bool>();
  j.progress = r[8].as<double>();
  j.stage = r[9].as<std::string>();
  j.error_code = r[10].as<std::string>();
  j.error_message = r[11].as<std::string>();
  j.create_ms = r[12].as<int64_t>();
  j.start_ms = r[13].as<int64_t>();
  j.end_ms = r[14].as<int64_t>();
  j.recording_path = r[15].as<std::string>();
  j.size_bytes = r[16].as<uint64_t>();
  j.meta = api::HexDecode(r[17].as<std::string>());
  return j;
}

}  // namespace

void PrepareJobReads(pqxx::connection& c) {
  c.prepare("job_by_id", std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = $1");
  c.prepare("labels_of_job", "SELECT key, value FROM job_labels WHERE job_id = $1");
  c.prepare("check_of_job", PgCheckOfJobSql());
}

namespace {

void LoadLabels(pqxx::transaction_base& t, const std::vector<JobRecord*>& jobs) {
  for (JobRecord* j : jobs) {
    for (const auto& row : t.exec_prepared("labels_of_job", j->id)) {
      j->labels[row[0].as<std::string>()] = row[1].as<std::string>();
    }
  }
}

std::optional<JobRecord> GetJobIn(pqxx::transaction_base& t, int64_t id) {
  auto r = t.exec_prepared("job_by_id", id);
  if (r.empty()) return std::nullopt;
  JobRecord j = RowToJob(r[0]);
  LoadLabels(t, {&j});
  LoadChecks(t, {&j});
  return j;
}

void NotifyJob(pqxx::transaction_base& t, int64_t id) {
  t.exec_params("SELECT pg_notify('mocapnoise_jobs', $1)", std::to_string(id));
}
void NotifyQueue(pqxx::transaction_base& t) { t.exec("SELECT pg_notify('mocapnoise_queue', '')"); }

UploadRecord RowToUpload(const pqxx::row& r) {
  return {r[0].as<std::string>(), r[1].as<std::string>(), api::HexDecode(r[2].as<std::string>()),
          r[3].as<std::string>(), r[4].as<int64_t>(),     r[5].as<int64_t>()};
}

}  // namespace

PgJobStore::PgJobStore(const std::string& dsn, std::string node, int max_attempts, double lease_s,
                       int connections)
    : dsn_(dsn),
      node_(std::move(node)),
      max_attempts_(max_attempts),
      lease_s_(lease_s),
      max_open_(std::max(2, connections)) {
  Migrate();
}

PgJobStore::~PgJobStore() { StopListening(); }

void PgJobStore::StopListening() {
  stop_ = true;
  if (listener_.joinable()) listener_.join();
}

std::unique_ptr<PgJobStore::Conn> PgJobStore::Connect() {
  try {
    return std::make_unique<Conn>(dsn_);
  } catch (const std::exception& e) {
    throw StoreError(std::string("cannot connect to PostgreSQL: ") + e.what());
  }
}

std::unique_ptr<PgJobStore::Conn> PgJobStore::Acquire() {
  std::unique_lock lock(mu_);
  cv_.wait(lock, [&] { return !idle_.empty() || open_ < max_open_; });
  if (!idle_.empty()) {
    auto c = std::move(idle_.back());
    idle_.pop_back();
    return c;
  }
  ++open_;
  lock.unlock();
  try {
    return Connect();
  } catch (...) {
    std::lock_guard relock(mu_);
    --open_;
    cv_.notify_one();
    throw;
  }
}

void PgJobStore::Release(std::unique_ptr<Conn> c, bool healthy) {
  std::lock_guard lock(mu_);
  if (healthy && c && c->c.is_open()) {
    idle_.push_back(std::move(c));
  } else {
    --open_;  // dropped: the next Acquire reconnects
  }
  cv_.notify_one();
}

void PgJobStore::Listen(std::function<void(int64_t)> job_changed,
                        std::function<void()> queue_changed) {
  job_changed_ = std::move(job_changed);
  queue_changed_ = std::move(queue_changed);
  listener_ = std::thread([this] { ListenLoop(); });
}

void PgJobStore::ListenLoop() {
  class Receiver final : public pqxx::notification_receiver {
   public:
    Receiver(pqxx::connection_base& c, const std::string& channel,
             std::function<void(const std::string&)> fn)
        : pqxx::notification_receiver(c, channel), fn_(std::move(fn)) {}
    void operator()(const std::string& payload, int) override { fn_(payload); }

   private:
    std::function<void(const std::string&)> fn_;
  };
  while (!stop_) {
    try {
      pqxx::connection c(dsn_);
      Receiver jobs(c, "mocapnoise_jobs", [this](const std::string& p) {
        if (job_changed_) job_changed_(std::atoll(p.c_str()));
      });
      Receiver queue(c, "mocapnoise_queue", [this](const std::string&) {
        if (queue_changed_) queue_changed_();
      });
      while (!stop_) c.await_notification(0, 200000);
    } catch (const std::exception& e) {
      spdlog::warn("PostgreSQL LISTEN connection: {}; reconnecting (polling meanwhile)", e.what());
      for (int i = 0; i < 10 && !stop_; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
}

CreateOutcome PgJobStore::CreateJob(const NewJob& nj) {
  const JobRecord& in = nj.job;
  return With([&](pqxx::work& t) -> CreateOutcome {
    // ON CONFLICT keeps a retried request idempotent even when two replicas race.
    auto r = t.exec_params(
        "INSERT INTO jobs (room, request_id, request_hash, state, max_attempts, create_ms, "
        "recording_path, size_bytes, meta_hex, lease_owner, lease_expires) VALUES "
        "($1,$2,$3,$4,$5,$6,$7,$8,$9, CASE WHEN $4 = 'RECEIVING' THEN $10 END, "
        "CASE WHEN $4 = 'RECEIVING' THEN now() + make_interval(secs => $11) END) "
        "ON CONFLICT (room, request_id) DO NOTHING RETURNING id",
        in.room, in.request_id, in.request_hash, std::string(JobStateName(in.state)), max_attempts_,
        api::NowUnixMs(), in.recording_path, static_cast<int64_t>(in.size_bytes),
        api::HexEncode(in.meta), node_, lease_s_);
    if (r.empty()) {
      auto e =
          t.exec_params("SELECT id, request_hash FROM jobs WHERE room = $1 AND request_id = $2",
                        in.room, in.request_id);
      int64_t id = e[0][0].as<int64_t>();
      bool same = e[0][1].as<std::string>() == in.request_hash;
      return {*GetJobIn(t, id), false, !same};
    }
    int64_t id = r[0][0].as<int64_t>();
    for (const auto& [k, v] : in.labels) {
      t.exec_params("INSERT INTO job_labels (job_id, key, value) VALUES ($1,$2,$3)", id, k, v);
    }
    if (!nj.link_upload_id.empty()) {
      t.exec_params("UPDATE uploads SET job_id = $1 WHERE upload_id = $2", id, nj.link_upload_id);
    }
    NotifyJob(t, id);
    if (in.state == JobState::kQueued) NotifyQueue(t);
    return {*GetJobIn(t, id), true, false};
  });
}

std::optional<JobRecord> PgJobStore::GetJob(int64_t id) {
  return With([&](pqxx::work& t) { return GetJobIn(t, id); });
}

std::optional<JobRecord> PgJobStore::FindByRequest(const std::string& room,
                                                   const std::string& request_id) {
  return With([&](pqxx::work& t) -> std::optional<JobRecord> {
    auto r =
        t.exec_params("SELECT id FROM jobs WHERE room = $1 AND request_id = $2", room, request_id);
    if (r.empty()) return std::nullopt;
    return GetJobIn(t, r[0][0].as<int64_t>());
  });
}

std::vector<JobRecord> PgJobStore::ListJobs(const JobFilter& f, int64_t before_id, int limit) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        std::string("SELECT ") + kJobColumns +
            " FROM jobs WHERE ($1 = '' OR room = $1) AND ($2 = '' OR state = $2) AND "
            "($3 = 0 OR id < $3) AND ($4 = '' OR EXISTS (SELECT 1 FROM job_labels WHERE job_id = "
            "jobs.id AND key = $4 AND value = $5)) ORDER BY id DESC LIMIT $6",
        f.room, std::string(f.state ? JobStateName(*f.state) : ""), before_id, f.label_key,
        f.label_value, limit);
    std::vector<JobRecord> out;
    for (const auto& row : r) out.push_back(RowToJob(row));
    std::vector<JobRecord*> ptrs;
    for (auto& j : out) ptrs.push_back(&j);
    LoadLabels(t, ptrs);
    LoadChecks(t, ptrs);
    return out;
  });
}

int64_t PgJobStore::CountJobs(const JobFilter& f) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "SELECT count(*) FROM jobs WHERE ($1 = '' OR room = $1) AND ($2 = '' OR state = $2) AND "
        "($3 = '' OR EXISTS (SELECT 1 FROM job_labels WHERE job_id = jobs.id AND key = $3 AND "
        "value = $4))",
        f.room, std::string(f.state ? JobStateName(*f.state) : ""), f.label_key, f.label_value);
    return r[0][0].as<int64_t>();
  });
}

std::optional<JobRecord> PgJobStore::ClaimNext(const std::string& worker) {
  return With([&](pqxx::work& t) -> std::optional<JobRecord> {
    // SKIP LOCKED: replicas claiming at the same moment take different rows, never wait.
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'RUNNING', attempt = attempt + 1, lease_owner = $1, "
        "lease_expires = now() + make_interval(secs => $2), start_ms = $3, progress = 0, "
        "stage = 'starting' WHERE id = (SELECT id FROM jobs WHERE state = 'QUEUED' ORDER BY id "
        "FOR UPDATE SKIP LOCKED LIMIT 1) RETURNING id",
        node_ + "/" + worker, lease_s_, api::NowUnixMs());
    if (r.empty()) return std::nullopt;
    int64_t id = r[0][0].as<int64_t>();
    NotifyJob(t, id);
    return GetJobIn(t, id);
  });
}

JobStore::Lease PgJobStore::Heartbeat(int64_t id, int attempt, double fraction,
                                      const std::string& stage) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET progress = $1, stage = $2, lease_expires = now() + make_interval(secs "
        "=> $3) WHERE id = $4 AND attempt = $5 AND state = 'RUNNING' RETURNING cancel_requested",
        fraction, stage, lease_s_, id, attempt);
    Lease lease;
    if (!r.empty()) {
      lease.owned = true;
      lease.cancel_requested = r[0][0].as<bool>();
      NotifyJob(t, id);
    }
    return lease;
  });
}

std::vector<int64_t> PgJobStore::KeepReceiving(const std::vector<int64_t>& ids) {
  if (ids.empty()) return {};
  std::string array = "{";
  for (size_t i = 0; i < ids.size(); ++i) array += (i ? "," : "") + std::to_string(ids[i]);
  array += "}";
  return With([&](pqxx::work& t) {
    std::set<int64_t> renewed;
    for (const auto& row : t.exec_params(
             "UPDATE jobs SET lease_expires = now() + make_interval(secs => $1) WHERE state = "
             "'RECEIVING' AND id = ANY($2::bigint[]) RETURNING id",
             lease_s_, array)) {
      renewed.insert(row[0].as<int64_t>());
    }
    std::vector<int64_t> ended;
    for (int64_t id : ids) {
      if (!renewed.contains(id)) ended.push_back(id);
    }
    return ended;
  });
}

int PgJobStore::RescueExpired() {
  return With([&](pqxx::work& t) {
    if (blamed_) {
      // Leases name "<node>/..." (node: host:pid); a job its owner did not die of gets its attempt
      // back.
      for (const auto& row :
           t.exec("SELECT id, coalesce(lease_owner, '') FROM jobs WHERE state = 'RUNNING' AND "
                  "lease_expires < now() FOR UPDATE")) {
        const auto id = row[0].as<int64_t>();
        const auto owner = row[1].as<std::string>();
        if (!blamed_(owner.substr(0, owner.find('/')), id)) {
          t.exec_params("UPDATE jobs SET max_attempts = max_attempts + 1 WHERE id = $1", id);
        }
      }
    }
    auto failed = t.exec_params(
        "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = $1, error_message = "
        "'the worker running it stopped answering ' || attempt || ' times; not retried again "
        "(poison-job limit)', lease_owner = NULL WHERE state = 'RUNNING' AND lease_expires < "
        "now() AND attempt >= max_attempts RETURNING id",
        api::NowUnixMs());
    auto requeued = t.exec(
        "UPDATE jobs SET state = 'QUEUED', lease_owner = NULL, progress = 0, stage = 'requeued: "
        "lease expired' WHERE state = 'RUNNING' AND lease_expires < now() RETURNING id");
    // A stream's job is held by the replica receiving it (KeepReceiving): once its lease runs
    // out that replica has stopped, and the stream cannot resume anywhere.
    auto lost = t.exec_params(
        "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = $1, error_message = "
        "'the server receiving the stream stopped (' || coalesce(lease_owner, '?') || ' renewed "
        "its lease no more); stream the samples again', lease_owner = NULL WHERE state = "
        "'RECEIVING' AND lease_expires < now() RETURNING id",
        api::NowUnixMs());
    for (const auto& row : failed) NotifyJob(t, row[0].as<int64_t>());
    for (const auto& row : lost) NotifyJob(t, row[0].as<int64_t>());
    for (const auto& row : requeued) NotifyJob(t, row[0].as<int64_t>());
    if (!requeued.empty()) NotifyQueue(t);
    return static_cast<int>(requeued.size());
  });
}

bool PgJobStore::Complete(int64_t id, int attempt, const std::string& result_json) {
  return CompleteWith(id, attempt, result_json, nullptr);
}

bool PgJobStore::CompleteChecked(int64_t id, int attempt, const std::string& result_json,
                                 const CheckRecord& check) {
  return CompleteWith(id, attempt, result_json, &check);
}

bool PgJobStore::CompleteWith(int64_t id, int attempt, const std::string& result_json,
                              const CheckRecord* check) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'SUCCEEDED', progress = 1, stage = 'done', end_ms = $1, "
        "lease_owner = NULL WHERE id = $2 AND attempt = $3 AND state = 'RUNNING' RETURNING id",
        api::NowUnixMs(), id, attempt);
    if (r.empty()) return false;
    t.exec_params("INSERT INTO results (job_id, result) VALUES ($1, $2)", id, result_json);
    if (check) InsertCheck(t, id, *check);
    NotifyJob(t, id);
    return true;
  });
}

bool PgJobStore::Fail(int64_t id, int attempt, const std::string& code,
                      const std::string& message) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'FAILED', error_code = $1, error_message = $2, end_ms = $3, "
        "lease_owner = NULL WHERE id = $4 AND attempt = $5 AND state = 'RUNNING' RETURNING id",
        code, message, api::NowUnixMs(), id, attempt);
    if (!r.empty()) NotifyJob(t, id);
    return !r.empty();
  });
}

bool PgJobStore::Requeue(int64_t id, int attempt) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'QUEUED', attempt = attempt - 1, lease_owner = NULL, progress = "
        "0, stage = 'requeued' WHERE id = $1 AND attempt = $2 AND state = 'RUNNING' RETURNING id",
        id, attempt);
    if (!r.empty()) {
      NotifyJob(t, id);
      NotifyQueue(t);
    }
    return !r.empty();
  });
}

bool PgJobStore::MarkCancelled(int64_t id, int attempt) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'CANCELLED', end_ms = $1, lease_owner = NULL, stage = "
        "'cancelled' WHERE id = $2 AND attempt = $3 AND state = 'RUNNING' RETURNING id",
        api::NowUnixMs(), id, attempt);
    if (!r.empty()) NotifyJob(t, id);
    return !r.empty();
  });
}

std::optional<JobRecord> PgJobStore::RequestCancel(int64_t id, const std::string& reason) {
  return With([&](pqxx::work& t) {
    t.exec_params(
        "UPDATE jobs SET state = CASE WHEN state IN ('QUEUED', 'RECEIVING') THEN 'CANCELLED' "
        "ELSE state END, end_ms = CASE WHEN state IN ('QUEUED', 'RECEIVING') THEN $1 ELSE end_ms "
        "END, stage = CASE WHEN state IN ('QUEUED', 'RECEIVING') THEN $3 ELSE stage "
        "END, cancel_requested = true WHERE id = $2 AND state IN ('QUEUED', 'RECEIVING', "
        "'RUNNING')",
        api::NowUnixMs(), id, CancelledStage(reason));
    NotifyJob(t, id);
    return GetJobIn(t, id);
  });
}

bool PgJobStore::CancelReceiving(int64_t id, const std::string& reason, const std::string& meta) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET end_ms = CASE WHEN state = 'RECEIVING' THEN $1 ELSE end_ms END, "
        "stage = CASE WHEN state = 'RECEIVING' THEN $2 ELSE stage END, state = 'CANCELLED', "
        "cancel_requested = true, meta_hex = $3 WHERE id = $4 AND state IN ('RECEIVING', "
        "'CANCELLED') RETURNING id",
        api::NowUnixMs(), CancelledStage(reason), api::HexEncode(meta), id);
    if (!r.empty()) NotifyJob(t, id);
    return !r.empty();
  });
}

bool PgJobStore::NoteReceived(int64_t id, const std::string& meta) {
  return With([&](pqxx::work& t) {
    return !t.exec_params(
                 "UPDATE jobs SET meta_hex = $1 WHERE id = $2 AND state = 'RECEIVING' "
                 "RETURNING id",
                 api::HexEncode(meta), id)
                .empty();
  });
}

bool PgJobStore::FailReceiving(int64_t id, const std::string& message, const std::string& meta) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'FAILED', error_code = 'ABORTED', end_ms = $1, error_message = "
        "$2, meta_hex = $3, lease_owner = NULL WHERE id = $4 AND state = 'RECEIVING' RETURNING id",
        api::NowUnixMs(), message, api::HexEncode(meta), id);
    if (!r.empty()) NotifyJob(t, id);
    return !r.empty();
  });
}

bool PgJobStore::FinishReceiving(int64_t id, const std::string& recording_path, uint64_t size_bytes,
                                 const std::string& meta) {
  return With([&](pqxx::work& t) {
    auto r = t.exec_params(
        "UPDATE jobs SET state = 'QUEUED', recording_path = $1, size_bytes = $2, meta_hex = $3 "
        "WHERE id = $4 AND state = 'RECEIVING' RETURNING id",
        recording_path, static_cast<int64_t>(size_bytes), api::HexEncode(meta), id);
    if (!r.empty()) {
      NotifyJob(t, id);
      NotifyQueue(t);
    }
    return !r.empty();
  });
}

std::optional<std::string> PgJobStore::GetResult(int64_t id) {
  return With([&](pqxx::work& t) -> std::optional<std::string> {
    auto r = t.exec_params("SELECT result FROM results WHERE job_id = $1", id);
    if (r.empty()) return std::nullopt;
    return r[0][0].as<std::string>();
  });
}

std::map<std::string, int64_t> PgJobStore::CountByState(const std::string& room) {
  return With([&](pqxx::work& t) {
    std::map<std::string, int64_t> out;
    for (const auto& row : t.exec_params(
             "SELECT state, count(*) FROM jobs WHERE $1 = '' OR room = $1 GROUP BY state", room)) {
      out[row[0].as<std::string>()] = row[1].as<int64_t>();
    }
    return out;
  });
}

std::map<std::string, std::map<std::string, int64_t>> PgJobStore::CountByRoom() {
  return With([&](pqxx::work& t) {
    std::map<std::string, std::map<std::string, int64_t>> out;
    for (const auto& row : t.exec("SELECT room, state, count(*) FROM jobs GROUP BY room, state")) {
      out[row[0].as<std::string>()][row[1].as<std::string>()] = row[2].as<int64_t>();
    }
    return out;
  });
}

int64_t PgJobStore::QueuedCount() {
  return With([&](pqxx::work& t) {
    return t.exec("SELECT count(*) FROM jobs WHERE state = 'QUEUED'")[0][0].as<int64_t>();
  });
}

int PgJobStore::RecoverInterrupted(const std::function<bool(int64_t)>&) {
  // Other replicas may be running jobs right now: only expired leases are ours to take.
  return RescueExpired();
}

void PgJobStore::PutUpload(const UploadRecord& u) {
  With([&](pqxx::work& t) {
    t.exec_params(
        "INSERT INTO uploads (upload_id, room, header_hex, spool_path, create_ms) VALUES "
        "($1,$2,$3,$4,$5) ON CONFLICT (upload_id) DO NOTHING",
        u.upload_id, u.room, api::HexEncode(u.header), u.spool_path, api::NowUnixMs());
  });
}

std::optional<UploadRecord> PgJobStore::GetUpload(const std::string& upload_id) {
  return With([&](pqxx::work& t) -> std::optional<UploadRecord> {
    auto r = t.exec_params(
        "SELECT upload_id, room, header_hex, spool_path, create_ms, job_id FROM uploads WHERE "
        "upload_id = $1",
        upload_id);
    if (r.empty()) return std::nullopt;
    return RowToUpload(r[0]);
  });
}

void PgJobStore::DeleteUpload(const std::string& upload_id) {
  With(
      [&](pqxx::work& t) { t.exec_params("DELETE FROM uploads WHERE upload_id = $1", upload_id); });
}

std::vector<UploadRecord> PgJobStore::ListUploads() {
  return With([&](pqxx::work& t) {
    std::vector<UploadRecord> out;
    for (const auto& row :
         t.exec("SELECT upload_id, room, header_hex, spool_path, create_ms, job_id FROM uploads")) {
      out.push_back(RowToUpload(row));
    }
    return out;
  });
}

std::vector<std::string> PgJobStore::RecordingPaths() {
  return With([&](pqxx::work& t) {
    std::vector<std::string> out;
    for (const auto& row : t.exec("SELECT recording_path FROM jobs WHERE recording_path != ''")) {
      out.push_back(row[0].as<std::string>());
    }
    return out;
  });
}

}  // namespace mocapnoise::server
