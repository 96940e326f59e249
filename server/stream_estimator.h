#pragma once
// Frames of open streams, and their running estimates computed on one background thread.

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "block_cache.h"
#include "frame_blocks.h"
#include "frames_file.h"
#include "jobs.h"
#include "memory_budget.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/v1/noise_analysis_service.grpc.pb.h"
#include "thread_priority.h"

namespace mocapnoise::server {

// Why an open stream's call is to end at its next message (or at its close), set from outside
// the call: CancelJob (here, or on another replica, seen in the store), the job ended elsewhere
// (another replica failed it once this one's lease had run out), or this server is stopping.
enum class StreamEnd : int { kOpen, kCancelled, kEndedElsewhere, kServerStopping };

// An open stream's frames, shared by its call and the estimator.
struct StreamBuffer {
  StreamBuffer(std::vector<std::string> marker_names, double rate, MemoryBudget* budget,
               BlockCache* cache)
      : markers(std::move(marker_names)), rate_hz(rate), frames(markers.size(), budget, cache) {}
  const std::vector<std::string> markers;
  const double rate_hz;
  FrameBlocks frames;
  std::atomic<bool> open{true};  // false once the stream ended: no more running estimates
  std::atomic<uint64_t> frames_received{0};        // accepted so far (GetJob shows it while open)
  std::atomic<StreamEnd> ended{StreamEnd::kOpen};  // the next message ends the call

  // Ends the stream for `why` (the first reason stays): its job keeps the frames received
  // until now, also when a batch being handled meanwhile lands after this. Then asks the call
  // to look at once (wake, set by the call), so an idle stream ends too. The count, or nullopt
  // when it had ended already.
  std::optional<uint64_t> End(StreamEnd why) {
    std::function<void()> wake_call;
    uint64_t kept;
    {
      std::lock_guard lock(end_mu_);
      if (ended != StreamEnd::kOpen) return std::nullopt;
      kept = frames_at_end_ = frames_received.load();
      ended = why;
      wake_call = wake;
    }
    if (wake_call) wake_call();
    return kept;
  }
  // The frames its job keeps: all received while open, those at End once ended.
  uint64_t FramesKept() {
    if (ended == StreamEnd::kOpen) return frames_received;
    std::lock_guard lock(end_mu_);
    return frames_at_end_;
  }
  // Set by the call once, before the stream is visible to others.
  std::function<void()> wake;

 private:
  std::mutex end_mu_;
  uint64_t frames_at_end_ = 0;  // under end_mu_
};

class StreamEstimator {
 public:
  explicit StreamEstimator(JobEvents& events) : events_(events), thread_([this] { Loop(); }) {}
  ~StreamEstimator() {
    {
      std::lock_guard lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  // Asks for a fresh estimate of the stream so far. It runs once the previous estimate of this
  // stream is at least a second old and older than 4x its own computing time (so estimates of
  // a long stream use at most about a fifth of one core); requests in between merge into one,
  // and the last frames of a burst are never left out.
  void Request(int64_t job_id, std::shared_ptr<StreamBuffer> buffer) {
    bool added;
    {
      std::lock_guard lock(mu_);
      auto now = std::chrono::steady_clock::now();
      auto nb = not_before_.find(job_id);
      auto due = nb == not_before_.end() ? now : std::max(now, nb->second);
      added = pending_.try_emplace(job_id, Pending{std::move(buffer), due}).second;
    }
    // A request already pending keeps its due time, which the thread is waiting for: waking
    // it for every batch (thousands a second) would only put it back to sleep.
    if (added) cv_.notify_all();
  }
  // An open stream's buffer, so status queries see how many frames it has received.
  void Open(int64_t job_id, const std::shared_ptr<StreamBuffer>& buffer) {
    std::lock_guard lock(mu_);
    open_[job_id] = buffer;
  }
  // Ends an open stream's call at once (StreamBuffer::End) for `why`; the first reason given
  // stays. The frames its job keeps; nullopt when the job is not an open stream here or had
  // ended already.
  std::optional<uint64_t> EndOpen(int64_t job_id, StreamEnd why) {
    std::shared_ptr<StreamBuffer> buffer;
    {
      std::lock_guard lock(mu_);
      auto it = open_.find(job_id);
      if (it == open_.end()) return std::nullopt;
      buffer = it->second.lock();
    }
    // Outside mu_: waking the call takes the timer's lock, and calls take mu_ under theirs.
    return buffer ? buffer->End(why) : std::nullopt;
  }
  // The same for every stream open here (the server is stopping).
  void EndAllOpen(StreamEnd why) {
    for (int64_t id : OpenJobs()) EndOpen(id, why);
  }
  // The jobs of the streams open here.
  std::vector<int64_t> OpenJobs() {
    std::lock_guard lock(mu_);
    std::vector<int64_t> ids;
    for (const auto& [id, buffer] : open_) {
      if (!buffer.expired()) ids.push_back(id);
    }
    return ids;
  }
  // Frames an open stream has received; nullopt for a job that is not an open stream here.
  std::optional<uint64_t> FramesReceived(int64_t job_id) {
    std::lock_guard lock(mu_);
    auto it = open_.find(job_id);
    if (it == open_.end()) return std::nullopt;
    auto buffer = it->second.lock();
    if (!buffer) return std::nullopt;
    return buffer->FramesKept();
  }
  void Forget(int64_t job_id) {
    std::lock_guard lock(mu_);
    open_.erase(job_id);
    pending_.erase(job_id);
    estimates_.erase(job_id);
    not_before_.erase(job_id);
  }
  std::vector<v1::RunningEstimate> Get(int64_t job_id) {
    std::lock_guard lock(mu_);
    auto it = estimates_.find(job_id);
    return it == estimates_.end() ? std::vector<v1::RunningEstimate>{} : it->second;
  }

  // The frames so far; copies them without holding up the stream's appends.
  static Recording Snapshot(const StreamBuffer& b) {
    const FrameBlocks::View v = b.frames.Snapshot();
    Recording rec = SizedRecording(b.markers, b.rate_hz, v.frames);
    for (uint64_t f = 0; f < v.frames; f += v.frames_per_block) {
      const uint64_t n = std::min(v.frames_per_block, v.frames - f);
      if (v.BlockOf(f).f32) {
        FillFrames(rec, f, n, static_cast<const float*>(v.FrameValues(f)));
      } else {
        FillFrames(rec, f, n, static_cast<const double*>(v.FrameValues(f)));
      }
    }
    rec.path = "stream";
    rec.format = RecordingFormat::kStream;
    return rec;
  }

 private:
  void Loop() {
    SetThisThreadRole(ThreadRole::kAnalysis);
    std::unique_lock lock(mu_);
    while (!stop_) {
      if (pending_.empty()) {
        cv_.wait(lock);
        continue;
      }
      auto next = std::min_element(
          pending_.begin(), pending_.end(),
          [](const auto& a, const auto& b) { return a.second.due < b.second.due; });
      if (next->second.due > std::chrono::steady_clock::now()) {
        const auto when = next->second.due;  // a copy: the entry may go while we wait
        cv_.wait_until(lock, when);
        continue;
      }
      const int64_t job_id = next->first;
      std::shared_ptr<StreamBuffer> buffer = std::move(next->second.buffer);
      pending_.erase(next);
      lock.unlock();
      std::vector<v1::RunningEstimate> est;
      const auto started = std::chrono::steady_clock::now();
      try {
        Recording rec = Snapshot(*buffer);
        AnalysisSpec spec;  // octave OADEV, no cleaning: a quick look, not the result
        spec.hampel.enabled = false;
        spec.threads = 1;
        ProgressSink sink;
        AnalysisResult r = Analyze(rec, spec, sink);
        for (const ChannelResult& c : r.channels) {
          if (c.curves.empty()) continue;  // not analysed yet (too few valid samples so far)
          v1::RunningEstimate e;
          e.set_channel(c.name);
          for (const DeviationPoint& p : c.curves.front().second) {
            e.add_tau_s(p.tau_s);
            e.add_adev(p.dev);
          }
          est.push_back(std::move(e));
        }
      } catch (const std::exception&) {
        // Too few samples so far; the next batch will try again.
      }
      lock.lock();
      if (!est.empty() && buffer->open) estimates_[job_id] = std::move(est);
      auto now = std::chrono::steady_clock::now();
      not_before_[job_id] = now + std::max<std::chrono::steady_clock::duration>(
                                      std::chrono::seconds(1), 4 * (now - started));
      lock.unlock();
      events_.Publish(job_id);
      lock.lock();
    }
  }

  JobEvents& events_;
  std::mutex mu_;
  std::condition_variable cv_;
  struct Pending {
    std::shared_ptr<StreamBuffer> buffer;
    std::chrono::steady_clock::time_point due;
  };
  std::map<int64_t, Pending> pending_;
  std::map<int64_t, std::vector<v1::RunningEstimate>> estimates_;
  std::map<int64_t, std::chrono::steady_clock::time_point> not_before_;
  std::map<int64_t, std::weak_ptr<StreamBuffer>> open_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace mocapnoise::server
