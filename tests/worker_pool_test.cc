// The worker pool against a store that fails where a real one can (a PostgreSQL blip, a full
// disk, a fenced-out attempt): the process must keep running, the job must end up where the
// store contract says, and the metrics must count only what the store accepted.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "convert.h"
#include "jobs.h"
#include "metrics.h"
#include "store/sqlite_job_store.h"

namespace mocapnoise::server {
namespace {

// A SQLite store whose settling calls can be made to throw or to report a lost attempt.
class FaultyStore : public JobStore {
 public:
  explicit FaultyStore(const std::string& path) : real_(path, 3, 30) {}

  std::atomic<bool> complete_throws{false};
  std::atomic<int> complete_failures{0};     // the next this many Complete calls throw
  std::atomic<bool> complete_fenced{false};  // Complete returns false: attempt superseded
  std::atomic<bool> fail_throws{false};
  std::atomic<bool> requeue_throws{false};
  std::atomic<int> complete_calls{0}, fail_calls{0}, requeue_calls{0};
  std::atomic<bool> get_throws{false};
  std::atomic<int> settle_calls{0};

  CreateOutcome CreateJob(const NewJob& job) override { return real_.CreateJob(job); }
  std::optional<JobRecord> GetJob(int64_t id) override {
    if (get_throws) throw StoreError("injected: connection to the store lost");
    return real_.GetJob(id);
  }
  std::optional<JobRecord> FindByRequest(const std::string& room,
                                         const std::string& request_id) override {
    return real_.FindByRequest(room, request_id);
  }
  std::vector<JobRecord> ListJobs(const JobFilter& filter, int64_t before_id, int limit) override {
    return real_.ListJobs(filter, before_id, limit);
  }
  std::optional<JobRecord> ClaimNext(const std::string& worker) override {
    return real_.ClaimNext(worker);
  }
  Lease Heartbeat(int64_t id, int attempt, double fraction, const std::string& stage) override {
    return real_.Heartbeat(id, attempt, fraction, stage);
  }
  int RescueExpired() override { return real_.RescueExpired(); }
  bool Complete(int64_t id, int attempt, const std::string& result_json) override {
    ++settle_calls;
    ++complete_calls;
    if (complete_throws) throw StoreError("injected: could not commit the result");
    if (complete_failures > 0) {
      --complete_failures;
      throw StoreError("injected: PostgreSQL connection lost");
    }
    if (complete_fenced) return false;
    return real_.Complete(id, attempt, result_json);
  }
  bool CompleteChecked(int64_t id, int attempt, const std::string& result_json,
                       const CheckRecord& check) override {
    return real_.CompleteChecked(id, attempt, result_json, check);
  }
  bool Fail(int64_t id, int attempt, const std::string& code, const std::string& message) override {
    ++settle_calls;
    ++fail_calls;
    if (fail_throws) throw StoreError("injected: could not store the failure");
    return real_.Fail(id, attempt, code, message);
  }
  bool Requeue(int64_t id, int attempt) override {
    ++settle_calls;
    ++requeue_calls;
    if (requeue_throws) throw StoreError("injected: could not re-queue");
    return real_.Requeue(id, attempt);
  }
  bool MarkCancelled(int64_t id, int attempt) override { return real_.MarkCancelled(id, attempt); }
  std::optional<JobRecord> RequestCancel(int64_t id, const std::string& reason) override {
    return real_.RequestCancel(id, reason);
  }
  bool CancelReceiving(int64_t id, const std::string& reason, const std::string& meta) override {
    return real_.CancelReceiving(id, reason, meta);
  }
  bool NoteReceived(int64_t id, const std::string& meta) override {
    return real_.NoteReceived(id, meta);
  }
  bool FailReceiving(int64_t id, const std::string& message, const std::string& meta) override {
    return real_.FailReceiving(id, message, meta);
  }
  bool FinishReceiving(int64_t id, const std::string& recording_path, uint64_t size_bytes,
                       const std::string& meta) override {
    return real_.FinishReceiving(id, recording_path, size_bytes, meta);
  }
  std::optional<std::string> GetResult(int64_t id) override { return real_.GetResult(id); }
  int64_t CountJobs(const JobFilter& filter) override { return real_.CountJobs(filter); }
  std::map<std::string, int64_t> CountByState(const std::string& room) override {
    return real_.CountByState(room);
  }
  std::map<std::string, std::map<std::string, int64_t>> CountByRoom() override {
    return real_.CountByRoom();
  }
  int64_t QueuedCount() override { return real_.QueuedCount(); }
  int RecoverInterrupted(const std::function<bool(int64_t job_id)>& suspects) override {
    return real_.RecoverInterrupted(suspects);
  }
  void PutUpload(const UploadRecord& upload) override { real_.PutUpload(upload); }
  std::optional<UploadRecord> GetUpload(const std::string& upload_id) override {
    return real_.GetUpload(upload_id);
  }
  void DeleteUpload(const std::string& upload_id) override { real_.DeleteUpload(upload_id); }
  std::vector<UploadRecord> ListUploads() override { return real_.ListUploads(); }
  std::vector<std::string> RecordingPaths() override { return real_.RecordingPaths(); }
  std::optional<BaselineRecord> CreateBaseline(const BaselineRecord& baseline) override {
    return real_.CreateBaseline(baseline);
  }
  std::optional<BaselineRecord> GetBaseline(const std::string& room,
                                            const std::string& name) override {
    return real_.GetBaseline(room, name);
  }
  std::vector<BaselineRecord> ListBaselines(const std::string& room) override {
    return real_.ListBaselines(room);
  }
  bool DeleteBaseline(const std::string& room, const std::string& name) override {
    return real_.DeleteBaseline(room, name);
  }
  std::vector<CheckRecord> ListChecks(int64_t baseline_id) override {
    return real_.ListChecks(baseline_id);
  }
  std::optional<CheckRecord> LatestCheck(int64_t baseline_id, int64_t except_job_id) override {
    return real_.LatestCheck(baseline_id, except_job_id);
  }
  std::optional<CheckRecord> FirstCheckOfRecording(int64_t baseline_id,
                                                   const std::string& recording_sha256,
                                                   int64_t except_job_id) override {
    return real_.FirstCheckOfRecording(baseline_id, recording_sha256, except_job_id);
  }
  int FillCheckDigests(const std::function<std::string(const CheckRecord&)>& digest_of) override {
    return real_.FillCheckDigests(digest_of);
  }

  SqliteJobStore& real() { return real_; }

 private:
  SqliteJobStore real_;
};

// Hears every change of a job and reads it back, as WatchJob does.
class ReadingListener : public JobListener {
 public:
  ReadingListener(JobStore& store, int64_t id) : store_(store), id_(id) {}
  void Notify() override {
    ++calls;
    store_.GetJob(id_);  // may throw when the store is down
  }
  std::atomic<int> calls{0};

 private:
  JobStore& store_;
  int64_t id_;
};

class WorkerPoolFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mocapnoise-pool-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    store_ = std::make_unique<FaultyStore>((dir_ / "jobs.db").string());
  }
  void TearDown() override {
    pool_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Queues the two-marker fixture (or `bytes` as a CSV when given) with a fast analysis;
  // `raw_meta`, when given, is stored as the job's meta instead of the serialized request.
  int64_t Queue(const std::string& request_id, const std::string& csv_bytes = "",
                const std::optional<std::string>& raw_meta = std::nullopt) {
    JobMeta meta;
    std::filesystem::path rec = dir_ / (request_id + (csv_bytes.empty() ? ".c3d" : ".csv"));
    if (csv_bytes.empty()) {
      std::filesystem::copy_file("tests/data/static_two_markers.c3d", rec);
      meta.format = pb::RECORDING_FORMAT_C3D;
    } else {
      std::ofstream(rec) << csv_bytes;
      meta.format = pb::RECORDING_FORMAT_CSV;
    }
    meta.file_name = rec.filename().string();
    meta.spec.set_estimators("oadev");
    meta.spec.set_channels("M1.x");
    NewJob n;
    n.job.room = "room-a";
    n.job.request_id = request_id;
    n.job.request_hash = request_id;
    n.job.state = JobState::kQueued;
    n.job.recording_path = rec.string();
    n.job.size_bytes = std::filesystem::file_size(rec);
    n.job.meta = raw_meta ? *raw_meta : SerializeMeta(meta);
    return store_->CreateJob(n).job.id;
  }

  void StartPool() {
    WorkerOptions o;
    o.workers = 1;
    o.threads_per_job = 1;
    o.metrics = &metrics_;
    o.store_retry_delay = std::chrono::milliseconds(10);
    pool_ = std::make_unique<WorkerPool>(*store_, events_, o);
    pool_->Start();
    pool_->Wake();
  }

  // Waits until the store saw `calls` settling calls (Complete/Fail) and the worker is idle.
  void WaitForSettle(int calls) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while ((store_->settle_calls < calls || pool_->busy() > 0) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_GE(store_->settle_calls, calls) << "the worker never settled the job";
    ASSERT_EQ(pool_->busy(), 0);
  }

  // Waits until job `id` is in `state` in the real store and the worker is idle.
  void WaitForState(int64_t id, JobState state) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while ((store_->real().GetJob(id)->state != state || pool_->busy() > 0) &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_EQ(JobStateName(store_->real().GetJob(id)->state), std::string(JobStateName(state)));
  }

  // The value of mocapnoise_jobs_finished_total{state=STATE}, 0 when the series is absent.
  double Finished(const std::string& state) {
    const std::string text = metrics_.Scrape();
    const std::string key = "mocapnoise_jobs_finished_total{state=\"" + state + "\"} ";
    const size_t at = text.find(key);
    return at == std::string::npos ? 0 : std::stod(text.substr(at + key.size()));
  }

  std::filesystem::path dir_;
  std::unique_ptr<FaultyStore> store_;
  JobEvents events_;
  Metrics metrics_;
  std::unique_ptr<WorkerPool> pool_;
};

// Issue 17, defect 1: a store error while storing a result reached std::terminate. Here the
// store is down for good: Complete (and its two retries) and the re-queue all throw.
TEST_F(WorkerPoolFaults, AStoreErrorOnCompleteAndOnRequeueLeavesTheProcessRunning) {
  const int64_t a = Queue("a");
  store_->complete_throws = true;
  store_->requeue_throws = true;
  StartPool();
  WaitForSettle(4);  // Complete threw three times, then the re-queue threw as well
  // The job is still the store's RUNNING job, to be rescued when its lease runs out.
  EXPECT_EQ(store_->real().GetJob(a)->state, JobState::kRunning);
  EXPECT_EQ(store_->fail_calls, 0) << "a store failure is not the job's";
  EXPECT_EQ(Finished("SUCCEEDED"), 0);
  EXPECT_EQ(Finished("FAILED"), 0);

  // The pool still works once the store is back.
  store_->complete_throws = false;
  store_->requeue_throws = false;
  const int64_t b = Queue("b");
  pool_->Wake();
  WaitForState(b, JobState::kSucceeded);
  EXPECT_EQ(Finished("SUCCEEDED"), 1);
}

// A store blip while storing the result (the job used to fail for good, with
// RESOURCE_EXHAUSTED "the server could not store the result"): the write is retried and the
// job succeeds in the same attempt.
TEST_F(WorkerPoolFaults, AStoreBlipOnCompleteIsRetriedAndTheJobSucceeds) {
  const int64_t a = Queue("a");
  store_->complete_failures = 1;
  StartPool();
  WaitForState(a, JobState::kSucceeded);
  EXPECT_EQ(store_->complete_calls, 2);
  EXPECT_EQ(store_->fail_calls, 0);
  EXPECT_EQ(store_->requeue_calls, 0);
  EXPECT_EQ(store_->real().GetJob(a)->attempt, 1);
  EXPECT_EQ(store_->real().GetJob(a)->error_code, "");
  EXPECT_EQ(Finished("FAILED"), 0);
  EXPECT_EQ(Finished("SUCCEEDED"), 1);
}

// A store that stays down longer than the retries: the job goes back to the queue without
// spending its attempt (it is not the job's failure) and succeeds when the store is back,
// even with max_attempts 3 and more failed writes than that.
TEST_F(WorkerPoolFaults, AStoreOutageOnCompleteRequeuesWithoutSpendingTheAttempt) {
  const int64_t a = Queue("a");
  store_->complete_failures = 3 * 4;  // four rounds of a write and its two retries
  StartPool();
  WaitForState(a, JobState::kSucceeded);
  EXPECT_EQ(store_->requeue_calls, 4);
  EXPECT_EQ(store_->fail_calls, 0);
  const JobRecord done = *store_->real().GetJob(a);
  EXPECT_EQ(done.attempt, 1) << "each re-queue gave the attempt back";
  EXPECT_EQ(done.error_code, "");
  EXPECT_EQ(Finished("FAILED"), 0);
  EXPECT_EQ(Finished("SUCCEEDED"), 1);
}

// Defect 1 on the failure path: a bad recording's Fail() throwing is caught too.
TEST_F(WorkerPoolFaults, AStoreErrorWhileFailingABadRecordingIsCaught) {
  const int64_t a = Queue("bad", "not,a,number\nx,y,z\n");
  store_->fail_throws = true;
  StartPool();
  WaitForSettle(1);
  EXPECT_EQ(store_->real().GetJob(a)->state, JobState::kRunning);
  // The analysis did fail, but the store did not hear it: the job is still RUNNING there (its
  // lease will bring it back), so the metrics do not count it as FAILED (as for SUCCEEDED).
  EXPECT_EQ(Finished("FAILED"), 0);
}

// A job whose stored request (meta) does not parse used to run with an empty spec, format
// auto and no file name (ParseMeta ignored the parse error). It fails now, as INTERNAL,
// naming the job and what its meta should be, and the worker goes on with the next job.
TEST_F(WorkerPoolFaults, AJobWithACorruptMetaFailsNamingItAndWhatWasExpected) {
  const int64_t a = Queue("corrupt", "", std::string("not a protobuf message"));
  JobRecord record = *store_->real().GetJob(a);
  try {
    ParseMeta(record);
    ADD_FAILURE() << "ParseMeta accepted a corrupt meta";
  } catch (const CorruptRecord& e) {
    EXPECT_NE(std::string(e.what()).find("jobs/" + std::to_string(a)), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not a serialized mocapnoise.v1.Job"), std::string::npos);
  }
  StartPool();
  WaitForState(a, JobState::kFailed);
  record = *store_->real().GetJob(a);
  EXPECT_EQ(record.error_code, "INTERNAL");
  EXPECT_NE(record.error_message.find("jobs/" + std::to_string(a) + ": the stored request (meta, " +
                                      "22 bytes) is not a serialized mocapnoise.v1.Job"),
            std::string::npos)
      << record.error_message;
  // JobToProto shows it without the request fields rather than with a half-parsed message.
  EXPECT_EQ(JobToProto(record).file_name(), "");
  EXPECT_EQ(JobToProto(record).name(), "jobs/" + std::to_string(a));

  const int64_t b = Queue("b");
  pool_->Wake();
  WaitForState(b, JobState::kSucceeded);
}

// Defect 1, the listeners: a watcher reading the job when the store is down throws on the
// worker thread that publishes; the worker survives and the job's result is stored.
TEST_F(WorkerPoolFaults, AListenerThatThrowsDoesNotStopTheWorker) {
  const int64_t a = Queue("a");
  auto listener = std::make_shared<ReadingListener>(*store_, a);
  events_.Subscribe(a, listener);
  store_->get_throws = true;
  StartPool();
  WaitForSettle(1);
  EXPECT_GT(listener->calls, 0);
  store_->get_throws = false;
  EXPECT_EQ(store_->real().GetJob(a)->state, JobState::kSucceeded);
  const int64_t b = Queue("b");
  pool_->Wake();
  WaitForSettle(2);
  EXPECT_EQ(store_->real().GetJob(b)->state, JobState::kSucceeded);
}

// Issue 17, defect 2: a result the store refused (fenced out) was counted as SUCCEEDED.
TEST_F(WorkerPoolFaults, AResultTheStoreRefusedIsNotCountedAsSucceeded) {
  Queue("a");
  store_->complete_fenced = true;
  StartPool();
  WaitForSettle(1);
  EXPECT_EQ(Finished("SUCCEEDED"), 0);
  store_->complete_fenced = false;
  Queue("b");
  pool_->Wake();
  WaitForSettle(2);
  EXPECT_EQ(Finished("SUCCEEDED"), 1);
}

}  // namespace
}  // namespace mocapnoise::server
