#include "job_watchers.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "call_support.h"
#include "frames_file.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;

namespace {

// WatchJob: the job now, then coalesced changes, until a final state.

class WatchReactor final : public grpc::ServerWriteReactor<v1::JobEvent> {
 public:
  WatchReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx,
               const std::string& name)
      : s_(s) {
    JobRecord job;
    Status st = s_.Visible(*ctx, name, &job);
    if (!st.ok()) {
      finished_ = true;
      Finish(st);
      return;
    }
    job_id_ = job.id;
    link_ = std::make_shared<Link<WatchReactor>>(this);
    s_.events().Subscribe(job_id_, link_);
    OnChanged(false);
  }

  void OnChanged(bool) {
    std::lock_guard lock(mu_);
    if (finished_ || final_sent_) return;
    if (writing_) {
      pending_ = true;
      return;
    }
    std::optional<JobRecord> job;
    try {
      job = s_.store().GetJob(job_id_);
    } catch (const std::exception& e) {  // on a timer, worker or LISTEN thread: never throw
      spdlog::warn("watch of job {}: {}", job_id_, e.what());
      return;  // the next change or poll tries again
    }
    if (!job) return;
    v1::Job pj = s_.ToProto(*job);
    std::string bytes = pj.SerializeAsString();
    if (bytes == last_) return;  // nothing new for this watcher
    last_ = std::move(bytes);
    *event_.mutable_job() = std::move(pj);
    final_sent_ = IsFinal(job->state);
    writing_ = true;
    StartWrite(&event_);
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard lock(mu_);
      writing_ = false;
      if (finished_) return;
      if (!ok || final_sent_) {
        finished_ = true;
        Finish(Status::OK);
        return;
      }
      if (!pending_) return;
      pending_ = false;
    }
    OnChanged(false);
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    if (!finished_ && !writing_) {
      finished_ = true;
      Finish(Status::CANCELLED);
    }
  }

  void OnDone() override {
    if (link_) link_->Clear();
    delete this;
  }

 private:
  NoiseAnalysisServiceImpl& s_;
  int64_t job_id_ = 0;
  std::shared_ptr<Link<WatchReactor>> link_;
  std::mutex mu_;
  v1::JobEvent event_;
  std::string last_;
  bool writing_ = false, pending_ = false, final_sent_ = false, finished_ = false;
};

// WaitJob: finishes at a final state or at the timeout, with the job as it is then.
class WaitReactor final : public grpc::ServerUnaryReactor {
 public:
  WaitReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx,
              const v1::WaitJobRequest& req, v1::Job* out)
      : s_(s), out_(out) {
    JobRecord job;
    Status st = s_.Visible(*ctx, req.name(), &job);
    if (!st.ok()) {
      finished_ = true;
      Finish(st);
      return;
    }
    auto timeout = std::chrono::milliseconds(60000);
    if (req.has_timeout()) {
      const auto& d = req.timeout();
      if (d.seconds() < 0 || d.nanos() < 0 || d.nanos() > 999999999 || d.seconds() > 600 ||
          (d.seconds() == 600 && d.nanos() > 0)) {
        finished_ = true;
        Finish({StatusCode::INVALID_ARGUMENT,
                "timeout must be between 0 and 600 s (nanos 0..999999999)"});
        return;
      }
      timeout = std::chrono::milliseconds(d.seconds() * 1000 + d.nanos() / 1000000);
    }
    link_ = std::make_shared<Link<WaitReactor>>(this);
    Arm(job.id, timeout);
  }

  void OnChanged(bool timed_out) {
    std::lock_guard lock(mu_);
    if (finished_) return;
    std::optional<JobRecord> job;
    try {
      job = s_.store().GetJob(job_id_);
    } catch (const std::exception& e) {
      if (!timed_out) return;  // the next change tries again
      finished_ = true;
      Finish(StoreStatus(e));
      return;
    }
    if (!job) return;
    if (!IsFinal(job->state) && !timed_out) return;
    *out_ = s_.ToProto(*job);
    finished_ = true;
    Finish(Status::OK);
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    if (!finished_) {
      finished_ = true;
      Finish(Status::CANCELLED);
    }
  }

  void OnDone() override {
    if (link_) link_->Clear();
    delete this;
  }

 private:
  void Arm(int64_t id, std::chrono::milliseconds timeout) {
    job_id_ = id;
    s_.events().Subscribe(id, link_);
    std::weak_ptr<Link<WaitReactor>> weak = link_;
    s_.timer().RunAt(std::chrono::steady_clock::now() + timeout, [weak] {
      if (auto l = weak.lock()) l->Timeout();
    });
    OnChanged(false);
  }

  NoiseAnalysisServiceImpl& s_;
  v1::Job* out_;
  int64_t job_id_ = 0;
  std::shared_ptr<Link<WaitReactor>> link_;
  std::mutex mu_;
  bool finished_ = false;
};

}  // namespace

grpc::ServerWriteReactor<v1::JobEvent>* NewWatchReactor(NoiseAnalysisServiceImpl& s,
                                                        grpc::CallbackServerContext* ctx,
                                                        const std::string& name) {
  return new WatchReactor(s, ctx, name);
}

grpc::ServerUnaryReactor* NewWaitReactor(NoiseAnalysisServiceImpl& s,
                                         grpc::CallbackServerContext* ctx,
                                         const v1::WaitJobRequest& req, v1::Job* out) {
  return new WaitReactor(s, ctx, req, out);
}

}  // namespace mocapnoise::server
