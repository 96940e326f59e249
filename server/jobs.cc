#include "jobs.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "convert.h"
#include "crash_blame.h"
#include "disk_reserve.h"
#include "dynamic_cost.h"
#include "error_status.h"
#include "job_analysis.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/api/heap_tuning.h"
#include "mocapnoise/api/recording_format.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/body.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/result_json.h"
#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/threads.h"
#include "rate_bounds.h"
#include "room_baseline.h"
#include "thread_priority.h"

namespace mocapnoise::server {

void JobEvents::Subscribe(int64_t job_id, const std::shared_ptr<JobListener>& listener) {
  std::lock_guard lock(mu_);
  // Drop dead entries of this job while we are here, so the map does not grow without bound.
  auto [lo, hi] = listeners_.equal_range(job_id);
  for (auto it = lo; it != hi;) it = it->second.expired() ? listeners_.erase(it) : std::next(it);
  listeners_.emplace(job_id, listener);
}

void JobEvents::Publish(int64_t job_id) {
  std::vector<std::shared_ptr<JobListener>> live;
  {
    std::lock_guard lock(mu_);
    auto [lo, hi] = listeners_.equal_range(job_id);
    for (auto it = lo; it != hi;) {
      if (auto l = it->second.lock()) {
        live.push_back(std::move(l));
        ++it;
      } else {
        it = listeners_.erase(it);
      }
    }
  }
  // Publishers are workers, estimators, the timer and the LISTEN thread: a listener that
  // fails (its store read, say) must not stop them, nor the listeners after it.
  for (auto& l : live) {
    try {
      l->Notify();
    } catch (const std::exception& e) {
      spdlog::error("job {}: a listener failed: {}", job_id, e.what());
    }
  }
}

void JobEvents::PublishSubscribed() {
  std::set<int64_t> ids;
  {
    std::lock_guard lock(mu_);
    for (const auto& [id, l] : listeners_) {
      if (!l.expired()) ids.insert(id);
    }
  }
  for (int64_t id : ids) Publish(id);
}

Timer::Timer() : thread_([this] { Loop(); }) {}

Timer::~Timer() { Stop(); }

void Timer::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
    due_.clear();
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Timer::RunAt(std::chrono::steady_clock::time_point when, std::function<void()> fn) {
  {
    std::lock_guard lock(mu_);
    due_.emplace(when, std::move(fn));
  }
  cv_.notify_all();
}

void Timer::RunEvery(std::chrono::steady_clock::duration period, std::function<void()> fn) {
  auto shared = std::make_shared<const std::function<void()>>(std::move(fn));
  (*shared)();
  RunAgain(period, shared);
}

void Timer::RunAgain(std::chrono::steady_clock::duration period,
                     const std::shared_ptr<const std::function<void()>>& fn) {
  RunAt(std::chrono::steady_clock::now() + period, [this, period, fn] {
    (*fn)();
    RunAgain(period, fn);
  });
}

void Timer::Loop() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    if (due_.empty()) {
      cv_.wait(lock);
      continue;
    }
    auto first = due_.begin();
    if (first->first > std::chrono::steady_clock::now()) {
      const auto when = first->first;  // a copy: Stop() may free the node while we wait
      cv_.wait_until(lock, when);
      continue;
    }
    auto fn = std::move(first->second);
    due_.erase(first);
    lock.unlock();
    fn();
    lock.lock();
  }
}

namespace {

// Progress to the store (a heartbeat, throttled) and to listeners; cancellation from CancelJob
// (any replica), shutdown, or a lost lease.
class JobSink final : public ProgressSink {
 public:
  JobSink(WorkerPool& pool, JobEvents& events, RunningJob& job, const std::atomic<bool>& stop,
          std::chrono::milliseconds interval)
      : pool_(pool), events_(events), job_(job), stop_(stop), interval_(interval) {}

  void Progress(double fraction, std::string_view stage) override {
    job_.progress = fraction;
    {
      std::lock_guard lock(job_.stage_mu);
      job_.stage = stage;
    }
    std::lock_guard lock(mu_);
    auto now = std::chrono::steady_clock::now();
    if (now - last_ < interval_ && fraction < 1) return;
    last_ = now;
    pool_.Beat(job_);
    events_.Publish(job_.id);
  }
  bool Cancelled() const override { return job_.cancel || job_.lost || stop_; }

 private:
  WorkerPool& pool_;
  JobEvents& events_;
  RunningJob& job_;
  const std::atomic<bool>& stop_;
  std::chrono::milliseconds interval_;
  std::mutex mu_;
  std::chrono::steady_clock::time_point last_{};
};

// Error messages name the file the client sent, not our spool path.
std::string ForClient(std::string message, const JobRecord& job, const std::string& file_name) {
  if (!job.recording_path.empty()) {
    for (size_t pos; (pos = message.find(job.recording_path)) != std::string::npos;) {
      message.replace(pos, job.recording_path.size(), file_name);
    }
  }
  return message;
}

}  // namespace

WorkerPool::WorkerPool(JobStore& store, JobEvents& events, WorkerOptions options)
    : store_(store), events_(events), options_(std::move(options)) {
  if (options_.workers < 1) options_.workers = 1;
  if (options_.threads_per_job <= 0) {
    options_.threads_per_job = std::max(1, ResolveThreads(0) / options_.workers);
  }
}

WorkerPool::~WorkerPool() { Stop(); }

void WorkerPool::Start() {
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this, i] { Loop(i); });
  keeper_ = std::thread([this] { Keeper(); });
}

void WorkerPool::Beat(RunningJob& job) {
  std::string stage;
  {
    std::lock_guard lock(job.stage_mu);
    stage = job.stage;
  }
  try {
    JobStore::Lease lease = store_.Heartbeat(job.id, job.attempt, job.progress, stage);
    if (!lease.owned && !job.lost) {
      job.lost = true;
      spdlog::warn("job {} attempt {}: lease lost (another attempt owns the job); stopping", job.id,
                   job.attempt);
    }
    if (lease.cancel_requested) job.cancel = true;
  } catch (const std::exception& e) {
    // The store is unreachable: keep working; the lease decides whether the result counts.
    spdlog::warn("job {}: heartbeat failed: {}", job.id, e.what());
  }
}

void WorkerPool::Keeper() {
  const auto beat = options_.lease / 3;
  const auto rescue = options_.lease / 2;
  auto next_rescue = std::chrono::steady_clock::now();
  std::unique_lock lock(mu_);
  while (!stopping_) {
    cv_.wait_for(lock, beat, [&] { return stopping_; });
    if (stopping_) break;
    std::vector<std::shared_ptr<RunningJob>> jobs;
    for (auto& [id, job] : running_) jobs.push_back(job);
    lock.unlock();
    for (auto& job : jobs) Beat(*job);
    if (std::chrono::steady_clock::now() >= next_rescue) {
      next_rescue = std::chrono::steady_clock::now() + rescue;
      try {
        if (int n = store_.RescueExpired(); n > 0) {
          spdlog::info("re-queued {} job(s) whose worker stopped renewing its lease", n);
          Wake();
        }
      } catch (const std::exception& e) {
        spdlog::warn("rescuing expired leases failed: {}", e.what());
      }
    }
    lock.lock();
  }
}

void WorkerPool::Wake() {
  {
    std::lock_guard lock(mu_);
    ++wake_generation_;
  }
  cv_.notify_all();
}

void WorkerPool::RequestStop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  stop_flag_ = true;
  cv_.notify_all();
}

void WorkerPool::Stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  stop_flag_ = true;
  cv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
  if (keeper_.joinable()) keeper_.join();
}

bool WorkerPool::Cancel(int64_t job_id) {
  std::lock_guard lock(mu_);
  auto it = running_.find(job_id);
  if (it == running_.end()) return false;
  it->second->cancel = true;
  return true;
}

void WorkerPool::Loop(int index) {
  SetThisThreadRole(ThreadRole::kAnalysis);
  const std::string worker = options_.node + "/" + std::to_string(index);
  uint64_t seen = 0;
  while (true) {
    {
      std::unique_lock lock(mu_);
      if (stopping_) return;
      seen = wake_generation_;
    }
    std::optional<JobRecord> job;
    try {
      job = RetryIfDiskFull(options_.free_disk_reserve, [&] { return store_.ClaimNext(worker); });
    } catch (const std::exception& e) {
      spdlog::error("worker {}: claim failed: {}", worker, e.what());
    }
    if (!job) {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, std::chrono::seconds(1),
                   [&] { return stopping_ || wake_generation_ != seen; });
      continue;
    }
    ++busy_;
    events_.Publish(job->id);
    bool store_failed = false;
    try {
      store_failed = Run(*job);
    } catch (const std::exception& e) {  // Run settles its own errors; this is a last resort
      spdlog::error("worker {}: job {}: {}", worker, job->id, e.what());
    }
    events_.Publish(job->id);
    api::ReleaseFreeHeap();
    --busy_;
    if (store_failed) {
      // Give the store a moment before claiming (most likely the same job) again.
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, options_.store_retry_delay, [&] { return stopping_; });
    }
  }
}

void WorkerPool::Finished(const char* state, std::chrono::steady_clock::time_point started) {
  if (!options_.metrics) return;
  options_.metrics->JobFinished(
      state, std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
}

bool WorkerPool::Settle(const JobRecord& job, const char* what,
                        const std::function<bool()>& write) {
  try {
    if (RetryIfDiskFull(options_.free_disk_reserve, write)) return true;
    spdlog::warn("job {}: attempt {} no longer owns the job; {} dropped", job.id, job.attempt,
                 what);
  } catch (const std::exception& e) {
    spdlog::error("job {}: storing {} failed: {}", job.id, what, e.what());
  }
  return false;
}

bool WorkerPool::StoreResult(const JobRecord& job, const std::string& json,
                             const std::optional<CheckRecord>& check) {
  for (int retry = 1;; ++retry) {
    try {
      const bool stored = RetryIfDiskFull(options_.free_disk_reserve, [&] {
        return check ? store_.CompleteChecked(job.id, job.attempt, json, *check)
                     : store_.Complete(job.id, job.attempt, json);
      });
      if (!stored) {
        spdlog::warn("job {}: attempt {} no longer owns the job; result dropped", job.id,
                     job.attempt);
      }
      return stored;
    } catch (const StoreError& e) {
      if (retry > options_.store_retries || stop_flag_) throw;
      spdlog::warn("job {}: storing the result failed ({}); retry {} of {} in {} ms", job.id,
                   e.what(), retry, options_.store_retries, options_.store_retry_delay.count());
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, options_.store_retry_delay, [&] { return stopping_; });
    }
  }
}

bool WorkerPool::Run(const JobRecord& job) {
  bool store_failed = false;
  auto running = std::make_shared<RunningJob>();
  running->id = job.id;
  running->attempt = job.attempt;
  running->cancel = job.cancel_requested;
  {
    std::lock_guard lock(mu_);
    running_[job.id] = running;
  }
  JobMeta meta;  // its file name is empty until ParseMeta read it
  auto started = std::chrono::steady_clock::now();
  SetCurrentJob(job.id);  // a crash from here on is this job's (poison-job guard)
  struct ClearCurrentJob {
    ~ClearCurrentJob() { SetCurrentJob(0); }
  } clear_current_job;
  auto fail = [&](const char* code, const std::string& why, bool internal) {
    const std::string message = ForClient(why, job, meta.file_name);
    const bool recorded =
        Settle(job, "the failure", [&] { return store_.Fail(job.id, job.attempt, code, message); });
    if (internal) {
      spdlog::error("job {} room={}: internal error: {}", job.id, job.room,
                    report::Escaped(message));
    } else {
      spdlog::info("job {} room={}: failed: {}", job.id, job.room, report::Escaped(message));
    }
    // The metrics count what the store holds.
    if (recorded) Finished(JobStateName(JobState::kFailed), started);
  };
  try {
    meta = ParseMeta(job);  // a corrupt one (CorruptRecord) fails the job as INTERNAL
    spdlog::info("job {} room={} attempt={}: analysing {} ({} bytes)", job.id, job.room,
                 job.attempt, report::Escaped(meta.file_name), job.size_bytes);
    JobSink sink(*this, events_, *running, stop_flag_, options_.progress_interval);
    const std::string json = AnalyseJob(job, meta, sink, options_);
    // Checked before the result is stored, so the job is never SUCCEEDED without its check.
    pb::RoomCheck check;
    const std::optional<CheckRecord> checked = CheckJob(store_, job, meta, json, &check);
    if (StoreResult(job, json, checked)) {
      double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      spdlog::info("job {} room={}: succeeded in {:.2f} s", job.id, job.room, s);
      if (checked) {
        spdlog::info("job {} room={}: check against baseline {}: {} {}", job.id, job.room,
                     report::Escaped(check.baseline()), check.verdict(),
                     report::Escaped(check.reason()));
        if (options_.metrics) ExportCheck(*options_.metrics, job.room, job.id, check);
      }
      Finished(JobStateName(JobState::kSucceeded), started);
    }
  } catch (const Cancelled&) {
    if (running->lost) {
      spdlog::info("job {} attempt {}: abandoned after losing its lease", job.id, job.attempt);
    } else if (running->cancel) {
      if (Settle(job, "the cancellation",
                 [&] { return store_.MarkCancelled(job.id, job.attempt); })) {
        spdlog::info("job {} room={}: cancelled", job.id, job.room);
        Finished(JobStateName(JobState::kCancelled), started);
      }
    } else {
      Settle(job, "the re-queue", [&] { return store_.Requeue(job.id, job.attempt); });
      spdlog::info("job {} room={}: stopped by shutdown, re-queued", job.id, job.room);
    }
  } catch (const StoreError& e) {
    // The store failed, not the job (a PostgreSQL blip, a full disk): the job goes back to the
    // queue without spending its attempt; when the store cannot take even that, it stays
    // RUNNING and its lease brings it back (RescueExpired).
    spdlog::error("job {} room={}: the store failed: {}", job.id, job.room, e.what());
    if (Settle(job, "the re-queue", [&] { return store_.Requeue(job.id, job.attempt); })) {
      spdlog::info("job {} room={}: re-queued after the store failure", job.id, job.room);
    }
    store_failed = true;
  } catch (const std::exception& e) {
    // The job's error code is the status a call would get (StatusFor); the request's own
    // faults and the server's bounds are logged as failures, the rest as internal errors.
    const grpc::Status st = StatusFor(e);
    const ErrorKind kind = KindOf(e);
    const bool requests_fault = kind == ErrorKind::kInput || kind == ErrorKind::kSpec ||
                                dynamic_cast<const OverLimit*>(&e) != nullptr;
    fail(StatusCodeName(st.error_code()), st.error_message(), !requests_fault);
  }
  std::lock_guard lock(mu_);
  running_.erase(job.id);
  return store_failed;
}

}  // namespace mocapnoise::server
