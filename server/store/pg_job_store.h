#pragma once
// PgJobStore: the JobStore of several mocapnoised replicas sharing one PostgreSQL (libpqxx).
// PostgreSQL is the queue and the source of truth:
//  * claims take the oldest QUEUED row with FOR UPDATE SKIP LOCKED, so replicas never claim
//    the same job and never wait for each other;
//  * a claim holds a lease (lease_expires, database clock) renewed by Heartbeat; RescueExpired
//    (any replica) re-queues jobs whose worker died, within max_attempts. A job spends an
//    attempt only for its own failures: when the crash blame (SetCrashBlame) clears it of its
//    owner's death (a SIGKILL, a deploy, a lost network), its max_attempts grows by one, so the
//    attempt number stays a fencing token that only ever increases;
//  * every write that ends or renews an attempt names (id, attempt, lease_owner): a zombie
//    worker whose lease was taken changes nothing (fencing);
//  * changes NOTIFY 'mocapnoise_jobs' (payload: job id) and new work 'mocapnoise_queue', so other
//    replicas' watchers and idle workers wake at once; NOTIFY is only a hint (callers also poll).
// Schema migrations run at construction under an advisory lock.

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "store/job_store.h"

namespace mocapnoise::server {

class PgJobStore final : public JobStore {
 public:
  // Connects (several connections), applies migrations. Throws StoreError.
  PgJobStore(const std::string& dsn, std::string node, int max_attempts = 3, double lease_s = 30,
             int connections = 4);
  ~PgJobStore() override;

  // Starts a thread that LISTENs and calls job_changed(id) / queue_changed().
  void Listen(std::function<void(int64_t)> job_changed, std::function<void()> queue_changed);
  void StopListening();  // joins the LISTEN thread (idempotent; the destructor calls it)

  // Whether the process `owner_node` (the `host:pid` of a lease) died of job `job_id`. Until it
  // is set every expired lease counts as the job's failure. Called inside RescueExpired.
  using CrashBlame = std::function<bool(const std::string& owner_node, int64_t job_id)>;
  void SetCrashBlame(CrashBlame blamed) { blamed_ = std::move(blamed); }

  CreateOutcome CreateJob(const NewJob& job) override;
  std::optional<JobRecord> GetJob(int64_t id) override;
  std::optional<JobRecord> FindByRequest(const std::string& room,
                                         const std::string& request_id) override;
  std::vector<JobRecord> ListJobs(const JobFilter& filter, int64_t before_id, int limit) override;
  int64_t CountJobs(const JobFilter& filter) override;
  std::optional<JobRecord> ClaimNext(const std::string& worker) override;
  Lease Heartbeat(int64_t id, int attempt, double fraction, const std::string& stage) override;
  int RescueExpired() override;
  std::vector<int64_t> KeepReceiving(const std::vector<int64_t>& ids) override;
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
  // Baselines and checks: pg_monitor_store.cc.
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
  bool CompleteWith(int64_t id, int attempt, const std::string& result_json,
                    const CheckRecord* check);
  struct Conn;  // a pqxx::connection (libpqxx connections are not thread-safe: one per call)
  std::unique_ptr<Conn> Connect();
  std::unique_ptr<Conn> Acquire();
  void Release(std::unique_ptr<Conn> c, bool healthy);
  template <typename F>
  auto With(F&& f);
  void Migrate();
  void ListenLoop();

  std::string dsn_, node_;
  int max_attempts_;
  double lease_s_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Conn>> idle_;
  int open_ = 0, max_open_;

  std::function<void(int64_t)> job_changed_;
  std::function<void()> queue_changed_;
  std::thread listener_;
  std::atomic<bool> stop_{false};
  CrashBlame blamed_;
};

}  // namespace mocapnoise::server
