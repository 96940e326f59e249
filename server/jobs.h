#pragma once
// The job machinery behind the service: in-process change notifications (JobEvents), a timer
// for WaitJob deadlines, and the fixed pool of workers that run analyses. RPC handlers never
// run an analysis; they enqueue through the store and listen here.

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "metrics.h"
#include "store/job_store.h"

namespace mocapnoise::server {

// Something that wants to hear that a job changed. Notify runs on the publishing thread and
// must be quick (a reactor starts a write or finishes); what it throws is logged and dropped.
class JobListener {
 public:
  virtual ~JobListener() = default;
  virtual void Notify() = 0;
};

class JobEvents {
 public:
  // The hub keeps weak references: a listener that is gone is simply skipped.
  void Subscribe(int64_t job_id, const std::shared_ptr<JobListener>& listener);
  void Publish(int64_t job_id);
  // Publishes every job somebody listens to (the polling fallback of a shared store).
  void PublishSubscribed();

 private:
  std::mutex mu_;
  std::multimap<int64_t, std::weak_ptr<JobListener>> listeners_;
};

// Runs callbacks at deadlines on one thread (WaitJob timeouts).
class Timer {
 public:
  Timer();
  ~Timer();
  void RunAt(std::chrono::steady_clock::time_point when, std::function<void()> fn);
  // Runs `fn` now, on the calling thread, then on the timer thread `period` after each run
  // ended, until Stop. What `fn` refers to must outlive the timer's thread.
  void RunEvery(std::chrono::steady_clock::duration period, std::function<void()> fn);
  // Drops what is still due and joins the thread (idempotent; the destructor calls it).
  void Stop();

 private:
  void Loop();
  void RunAgain(std::chrono::steady_clock::duration period,
                const std::shared_ptr<const std::function<void()>>& fn);
  std::mutex mu_;
  std::condition_variable cv_;
  std::multimap<std::chrono::steady_clock::time_point, std::function<void()>> due_;
  bool stop_ = false;
  std::thread thread_;
};

struct WorkerOptions {
  int workers = 2;
  std::string node = "local";
  // Threads each analysis may use for its channels (0: cores / workers).
  int threads_per_job = 0;
  // Store progress at most this often; listeners hear every stored change.
  std::chrono::milliseconds progress_interval{250};
  // Leases: running jobs are renewed every lease/3 and expired leases rescued every lease/2.
  // Must match the store's lease duration.
  std::chrono::milliseconds lease{30000};
  Metrics* metrics = nullptr;  // optional
  // Bounds checked after reading a recording and before analysing it, so a small file that
  // declares a huge rate or 10^5 columns fails fast instead of taking the node's memory.
  double max_rate_hz = 1e5;
  size_t max_channels = 3000;
  uint64_t max_job_memory_bytes = uint64_t{4} << 30;
  uint64_t max_result_bytes = uint64_t{64} << 20;
  // Called when a store write found the disk full; true when it freed space (DiskReserve), and
  // the write is tried once more.
  std::function<bool()> free_disk_reserve;
  // A store error while storing a result (a PostgreSQL blip, a full disk) is the store's
  // fault, not the job's: the write is retried this many times, store_retry_delay apart, and
  // then the job goes back to the queue without spending its attempt (the worker waits
  // store_retry_delay before it claims again). It is never failed for it.
  int store_retries = 2;
  std::chrono::milliseconds store_retry_delay{1000};
};

// One analysis in progress on this node.
struct RunningJob {
  int64_t id = 0;
  int attempt = 0;
  std::atomic<bool> cancel{false};  // CancelJob (here or on another replica)
  std::atomic<bool> lost{false};    // the lease was taken: write nothing
  std::atomic<double> progress{0};
  std::mutex stage_mu;
  std::string stage;
};

class WorkerPool {
 public:
  WorkerPool(JobStore& store, JobEvents& events, WorkerOptions options);
  ~WorkerPool();
  void Start();
  // A job was queued: wake an idle worker (they also poll every second).
  void Wake();
  // Stop() in two steps: ask running analyses to stop now (shutdown begins) ...
  void RequestStop();
  // ... and wait: running analyses are stopped and their jobs re-queued without spending an
  // attempt. Returns when every worker has exited.
  void Stop();
  // Asks a running analysis of this job to stop (CancelJob); false when it does not run here.
  bool Cancel(int64_t job_id);
  int busy() const { return busy_.load(); }
  int size() const { return options_.workers; }

  // Renews the lease of `job` and applies what the store says (lost, cancelled).
  void Beat(RunningJob& job);

 private:
  void Loop(int index);
  void Keeper();
  // Runs and settles one claimed job; true when the store failed (the job was given back).
  bool Run(const JobRecord& job);
  // Complete with store_retries retries; false when the attempt was fenced out. Throws the
  // last StoreError when every retry failed (or the pool is stopping).
  bool StoreResult(const JobRecord& job, const std::string& json,
                   const std::optional<CheckRecord>& check);
  // Writes a job's end (write() returns false when the attempt was fenced out); true when the
  // store took it. A store failure here (disk full, PostgreSQL gone) is logged, never thrown
  // (this runs inside catch handlers): the job keeps its lease-bound RUNNING state and is
  // rescued or recovered later.
  bool Settle(const JobRecord& job, const char* what, const std::function<bool()>& write);
  void Finished(const char* state, std::chrono::steady_clock::time_point started);

  JobStore& store_;
  JobEvents& events_;
  WorkerOptions options_;
  std::vector<std::thread> threads_;
  std::thread keeper_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  uint64_t wake_generation_ = 0;
  std::atomic<bool> stop_flag_{false};
  std::atomic<int> busy_{0};
  std::map<int64_t, std::shared_ptr<RunningJob>> running_;
};

}  // namespace mocapnoise::server
