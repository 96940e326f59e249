#pragma once
// SqliteJobStore: the embedded default store, one database file in the data directory.
// WAL journal with synchronous=FULL, so a commit that returned survives a crash of the process
// or of the machine. One writer connection behind a mutex and a pool of reader connections
// (one per concurrent reader): statements are short (results are small JSON documents;
// recordings live in spool files), readers never wait for a commit's fsync, and no reader
// waits for another.

#include <sqlite3.h>

#include <mutex>

#include "store/job_store.h"
#include "store/sqlite_connection.h"
#include "store/sqlite_read_pool.h"

namespace mocapnoise::server {

class SqliteJobStore final : public JobStore {
 public:
  // Opens (creating if needed) `path` and applies the schema. Throws StoreError.
  explicit SqliteJobStore(const std::string& path, int max_attempts = 3, double lease_s = 30);
  ~SqliteJobStore() override;

  CreateOutcome CreateJob(const NewJob& job) override;
  std::optional<JobRecord> GetJob(int64_t id) override;
  std::optional<JobRecord> FindByRequest(const std::string& room,
                                         const std::string& request_id) override;
  std::vector<JobRecord> ListJobs(const JobFilter& filter, int64_t before_id, int limit) override;
  int64_t CountJobs(const JobFilter& filter) override;
  std::optional<JobRecord> ClaimNext(const std::string& worker) override;
  Lease Heartbeat(int64_t id, int attempt, double fraction, const std::string& stage) override;
  int RescueExpired() override;
  bool Complete(int64_t id, int attempt, const std::string& result_json) override;
  bool CompleteChecked(int64_t id, int attempt, const std::string& result_json,
                       const CheckRecord& check) override;
  bool Fail(int64_t id, int attempt, const std::string& code, const std::string& message) override;
  bool Requeue(int64_t id, int attempt) override;
  bool MarkCancelled(int64_t id, int attempt) override;
  std::optional<JobRecord> RequestCancel(int64_t id, const std::string& reason) override;
  bool CancelReceiving(int64_t id, const std::string& reason, const std::string& meta) override;
  bool NoteReceived(int64_t id, const std::string& meta) override;
  bool FailReceiving(int64_t id, const std::string& message, const std::string& meta) override;
  bool FinishReceiving(int64_t id, const std::string& recording_path, uint64_t size_bytes,
                       const std::string& meta) override;
  std::optional<std::string> GetResult(int64_t id) override;
  std::map<std::string, int64_t> CountByState(const std::string& room) override;
  std::map<std::string, std::map<std::string, int64_t>> CountByRoom() override;
  int64_t QueuedCount() override;
  int RecoverInterrupted(const std::function<bool(int64_t)>& suspects) override;
  void PutUpload(const UploadRecord& upload) override;
  std::optional<UploadRecord> GetUpload(const std::string& upload_id) override;
  void DeleteUpload(const std::string& upload_id) override;
  std::vector<UploadRecord> ListUploads() override;
  std::vector<std::string> RecordingPaths() override;
  // Baselines and checks: sqlite_monitor_store.cc.
  std::optional<BaselineRecord> CreateBaseline(const BaselineRecord& baseline) override;
  std::optional<BaselineRecord> GetBaseline(const std::string& room,
                                            const std::string& name) override;
  std::vector<BaselineRecord> ListBaselines(const std::string& room) override;
  bool DeleteBaseline(const std::string& room, const std::string& name) override;
  std::vector<CheckRecord> ListChecks(int64_t baseline_id) override;
  std::optional<CheckRecord> LatestCheck(int64_t baseline_id, int64_t except_job_id) override;
  std::optional<CheckRecord> FirstCheckOfRecording(int64_t baseline_id,
                                                   const std::string& recording_sha256,
                                                   int64_t except_job_id) override;
  int FillCheckDigests(const std::function<std::string(const CheckRecord&)>& digest_of) override;

 private:
  static const char* const kMonitorSchema;
  void MigrateChecks();
  void Exec(const char* sql);
  std::optional<JobRecord> GetJobLocked(SqliteConnection& db, int64_t id);
  void LoadLabels(SqliteConnection& db, JobRecord& job);
  static void LoadCheck(SqliteConnection& db, JobRecord& job);
  bool CompleteWith(int64_t id, int attempt, const std::string& result_json,
                    const CheckRecord* check);
  void InsertCheck(int64_t job_id, const CheckRecord& check);  // inside the writer's transaction

  std::mutex mu_;        // the writer
  SqliteConnection db_;  // the writer, with its prepared statements
  std::string path_;
  SqliteReadPool reads_{path_};  // after path_, which it is built from
  int max_attempts_;
  int64_t lease_ms_;
};

}  // namespace mocapnoise::server
