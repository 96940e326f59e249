#pragma once
// JobStore: the one interface between the service and its durable state (jobs, results,
// uploads). The embedded default is SqliteJobStore; a PostgreSQL store implements the same
// contract for several replicas.
//
// Invariants every implementation keeps:
//  * (room, request_id) is unique: CreateJob with a known pair returns the existing job, or
//    reports a conflict when the request hash differs.
//  * A job leaves RUNNING only through the calls below that name its current attempt
//    (fencing): a worker whose attempt was superseded cannot overwrite the new one.
//  * A RUNNING job holds a lease that its worker renews with Heartbeat; RescueExpired puts
//    jobs whose lease ran out (their worker died) back in the queue, within max_attempts.
//  * Complete writes the result and the SUCCEEDED state in one transaction.
//  * A call that returns has made its change durable (synchronous commit).
//  * (room, baseline name) is unique; a job has at most one check, written with its result.

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/error.h"

namespace mocapnoise::server {

enum class JobState { kReceiving, kQueued, kRunning, kSucceeded, kFailed, kCancelled };
const char* JobStateName(JobState s);  // "QUEUED", ...
std::optional<JobState> ParseJobState(const std::string& name);
// The stage a job cancelled before it ran shows: "cancelled: <reason>", or "cancelled".
std::string CancelledStage(const std::string& reason);
inline bool IsFinal(JobState s) {
  return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled;
}

// A job's check against its room's baseline (server/room_baseline.h).
struct CheckRecord {
  int64_t job_id = 0;
  int64_t baseline_id = 0;
  std::string verdict;  // ok | warn | alert | not_checked
  std::string body;     // serialized mocapnoise.v1.RoomCheck; opaque to the store
  int64_t create_ms = 0;
  // Hex SHA-256 of the checked recording ("" when the check saw none): the repeat rule's key,
  // indexed per baseline.
  std::string recording_sha256;
};

// A room baseline: its members and the values built from them.
struct BaselineRecord {
  int64_t id = 0;  // assigned by the store, never reused
  std::string room, name;
  std::vector<int64_t> member_ids;  // oldest first
  std::string selection;            // how the members were chosen, in words
  std::string body;                 // serialized mocapnoise.v1.Baseline; opaque to the store
  int64_t create_ms = 0;
};

struct JobRecord {
  int64_t id = 0;
  std::string room;
  std::string request_id;
  std::string request_hash;  // hex SHA-256 of what the client asked for
  JobState state = JobState::kQueued;
  int attempt = 0;
  int max_attempts = 3;
  bool cancel_requested = false;
  double progress = 0;
  std::string stage;
  std::string error_code, error_message;
  int64_t create_ms = 0, start_ms = 0, end_ms = 0;  // Unix ms; 0 = not yet
  std::string recording_path;
  uint64_t size_bytes = 0;
  std::map<std::string, std::string> labels;
  // Serialized mocapnoise.v1.Job with the immutable request fields (file name, format, spec,
  // capture time); opaque to the store.
  std::string meta;
  std::optional<CheckRecord> check;
};

struct NewJob {
  JobRecord job;               // id, attempt and times are assigned by the store
  std::string link_upload_id;  // marks this upload as consumed in the same transaction
};

struct CreateOutcome {
  JobRecord job;
  bool created = false;
  bool conflict = false;  // same request_id, different request
};

struct JobFilter {
  std::string room;  // empty: any
  std::optional<JobState> state;
  std::string label_key, label_value;  // empty key: any
};

struct UploadRecord {
  std::string upload_id;
  std::string room;
  std::string header;      // serialized UploadHeader
  std::string spool_path;  // partial bytes
  int64_t create_ms = 0;
  int64_t job_id = 0;  // 0 until the trailer was accepted
};

// The job store failed (disk full, database unreachable): never the caller's fault.
class StoreError : public Error {
 public:
  using Error::Error;
};

// A store error caused by a full disk (SQLite "database or disk is full", PostgreSQL "No
// space left on device"), as opposed to an unreachable or broken store.
inline bool IsDiskFull(const std::exception& e) {
  const std::string_view what = e.what();
  return what.find("disk is full") != what.npos || what.find("No space") != what.npos;
}

class JobStore {
 public:
  virtual ~JobStore() = default;

  virtual CreateOutcome CreateJob(const NewJob& job) = 0;
  virtual std::optional<JobRecord> GetJob(int64_t id) = 0;
  virtual std::optional<JobRecord> FindByRequest(const std::string& room,
                                                 const std::string& request_id) = 0;
  // Newest first, ids below before_id (0: from the newest).
  virtual std::vector<JobRecord> ListJobs(const JobFilter& filter, int64_t before_id,
                                          int limit) = 0;
  // How many jobs ListJobs would give for `filter` without a limit or before_id.
  virtual int64_t CountJobs(const JobFilter& filter) = 0;

  // Oldest QUEUED job -> RUNNING with attempt + 1 and a lease of lease_s, or nothing.
  virtual std::optional<JobRecord> ClaimNext(const std::string& worker) = 0;
  // Renews the lease of a running attempt and stores its progress. `owned` is false when the
  // attempt lost the job (lease taken after expiry, or the job left RUNNING): the worker must
  // stop and write nothing. `cancel_requested` carries CancelJob from any replica.
  struct Lease {
    bool owned = false;
    bool cancel_requested = false;
  };
  virtual Lease Heartbeat(int64_t id, int attempt, double fraction, const std::string& stage) = 0;
  // RUNNING jobs whose lease expired go back to QUEUED (or FAILED once max_attempts were
  // spent); a shared store also FAILs RECEIVING jobs whose lease expired (the replica
  // receiving the stream stopped). Returns how many were re-queued.
  virtual int RescueExpired() = 0;
  // The streams this process has open (RECEIVING jobs) are still being received: a shared
  // store renews their lease (taken at CreateJob), so that another replica's RescueExpired
  // ends them only once this process has stopped. Nothing for a store only this process uses
  // (its restart ends them: RecoverInterrupted). Returns those of `ids` that are no longer
  // RECEIVING (cancelled or failed by another replica): their streams are to end.
  virtual std::vector<int64_t> KeepReceiving(const std::vector<int64_t>& ids) {
    (void)ids;
    return {};
  }
  virtual bool Complete(int64_t id, int attempt, const std::string& result_json) = 0;
  // Complete, and the job's check (check.job_id == id) in the same transaction.
  virtual bool CompleteChecked(int64_t id, int attempt, const std::string& result_json,
                               const CheckRecord& check) = 0;
  virtual bool Fail(int64_t id, int attempt, const std::string& code,
                    const std::string& message) = 0;
  // Back to QUEUED without spending the attempt (graceful shutdown).
  virtual bool Requeue(int64_t id, int attempt) = 0;
  virtual bool MarkCancelled(int64_t id, int attempt) = 0;
  // QUEUED/RECEIVING -> CANCELLED at once, with stage "cancelled: <reason>" (who or what
  // cancelled it, e.g. a stream that went idle); RUNNING -> cancel_requested. Final: unchanged.
  virtual std::optional<JobRecord> RequestCancel(int64_t id, const std::string& reason) = 0;
  // RECEIVING -> CANCELLED with stage "cancelled: <reason>" and the stream's `meta` (how many
  // frames it had taken in), when a stream ends in an error; a stream CancelJob cancelled
  // already gets its `meta` and keeps its stage. False when it was neither.
  virtual bool CancelReceiving(int64_t id, const std::string& reason, const std::string& meta) = 0;
  // A RECEIVING job's `meta` while its stream goes on (the frames on disk so far), so that a
  // job a stop of the server ends still says how far its stream got. False when not RECEIVING.
  virtual bool NoteReceived(int64_t id, const std::string& meta) = 0;
  // RECEIVING -> FAILED (ABORTED, `message`) with the stream's `meta`: the server stopped while
  // the stream was open, and a stream cannot resume. False when not RECEIVING.
  virtual bool FailReceiving(int64_t id, const std::string& message, const std::string& meta) = 0;
  // RECEIVING -> QUEUED once a stream's recording is on disk.
  virtual bool FinishReceiving(int64_t id, const std::string& recording_path, uint64_t size_bytes,
                               const std::string& meta) = 0;

  virtual std::optional<std::string> GetResult(int64_t id) = 0;
  // Jobs by state, of one room (empty: every room).
  virtual std::map<std::string, int64_t> CountByState(const std::string& room) = 0;
  // Every room that has a job, with its jobs by state (one query, however many rooms).
  virtual std::map<std::string, std::map<std::string, int64_t>> CountByRoom() = 0;
  // Jobs waiting for a worker (cheap: the queued-job index), checked on every submission.
  virtual int64_t QueuedCount() = 0;

  // Start-up recovery of a single-node store: RUNNING jobs go back to QUEUED. Only a job that
  // `suspects` names (it crashed the server: CrashSuspects) has spent the attempt, and is
  // FAILED ("interrupted N times", poison-job guard) once max_attempts are spent; the others
  // get the attempt back. RECEIVING jobs (their stream died with the server) are FAILED. A
  // shared store leaves other replicas' jobs to RescueExpired. Returns the number re-queued.
  virtual int RecoverInterrupted(const std::function<bool(int64_t job_id)>& suspects) = 0;

  virtual void PutUpload(const UploadRecord& upload) = 0;  // insert, or keep the existing row
  virtual std::optional<UploadRecord> GetUpload(const std::string& upload_id) = 0;
  virtual void DeleteUpload(const std::string& upload_id) = 0;
  virtual std::vector<UploadRecord> ListUploads() = 0;
  virtual std::vector<std::string> RecordingPaths() = 0;  // of every job, for the orphan sweep

  // Room baselines. Create returns the stored record (id, create_ms), or nothing when the
  // room already has a baseline of that name.
  virtual std::optional<BaselineRecord> CreateBaseline(const BaselineRecord& baseline) = 0;
  virtual std::optional<BaselineRecord> GetBaseline(const std::string& room,
                                                    const std::string& name) = 0;
  // Newest first; empty room: every room's.
  virtual std::vector<BaselineRecord> ListBaselines(const std::string& room) = 0;
  // False when there was none. The checks made against it stay with their jobs.
  virtual bool DeleteBaseline(const std::string& room, const std::string& name) = 0;
  // The checks made against a baseline, oldest first (in the order they were stored).
  virtual std::vector<CheckRecord> ListChecks(int64_t baseline_id) = 0;
  // The newest of them whose verdict is not not_checked, leaving out except_job_id's (a job
  // checked again must not count itself): one indexed read, what the next check continues
  // the EWMA from.
  virtual std::optional<CheckRecord> LatestCheck(int64_t baseline_id, int64_t except_job_id) = 0;
  // The oldest stored check against the baseline of the recording `recording_sha256` (not
  // empty) whose verdict is not not_checked, leaving out except_job_id's: one indexed read,
  // whether a job re-analyses a recording already checked (the repeat rule).
  virtual std::optional<CheckRecord> FirstCheckOfRecording(int64_t baseline_id,
                                                           const std::string& recording_sha256,
                                                           int64_t except_job_id) = 0;
  // A store from before the digest had its column keeps the digest only inside each check's
  // body: each such check gets digest_of(check) stored (once; later calls find none). Returns
  // how many were filled.
  virtual int FillCheckDigests(const std::function<std::string(const CheckRecord&)>& digest_of) = 0;
};

}  // namespace mocapnoise::server
