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

// What WatchJob and WaitJob share: the caller's view of one job, the link through which the
// event hub (and the timer) call Self::OnChanged, and finishing exactly once.
template <typename Self, typename Reactor>
class JobFollower : public Reactor {
 public:
  void OnDone() override {
    if (link_) link_->Clear();
    delete static_cast<Self*>(this);
  }

 protected:
  explicit JobFollower(NoiseAnalysisServiceImpl& s) : s_(s) {}

  // The job the caller may see, or finishes the call with why not (false).
  bool Open(grpc::CallbackServerContext& ctx, const std::string& name, JobRecord* job) {
    Status st = s_.Visible(ctx, name, job);
    if (!st.ok()) FinishOnce(st);
    return st.ok();
  }
  // From here on every change of the job calls Self::OnChanged.
  void Follow(int64_t id) {
    job_id_ = id;
    link_ = std::make_shared<Link<Self>>(static_cast<Self*>(this));
    s_.events().Subscribe(id, link_);
  }
  void FinishOnce(const Status& st) {
    finished_ = true;
    this->Finish(st);
  }

  NoiseAnalysisServiceImpl& s_;
  int64_t job_id_ = 0;
  std::shared_ptr<Link<Self>> link_;
  std::mutex mu_;
  bool finished_ = false;
};

// WatchJob: the job now, then coalesced changes, until a final state.
class WatchReactor final
    : public JobFollower<WatchReactor, grpc::ServerWriteReactor<v1::JobEvent>> {
 public:
  WatchReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx,
               const std::string& name)
      : JobFollower(s) {
    JobRecord job;
    if (!Open(*ctx, name, &job)) return;
    Follow(job.id);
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
        FinishOnce(Status::OK);
        return;
      }
      if (!pending_) return;
      pending_ = false;
    }
    OnChanged(false);
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    if (!finished_ && !writing_) FinishOnce(Status::CANCELLED);  // else OnWriteDone finishes
  }

 private:
  v1::JobEvent event_;
  std::string last_;
  bool writing_ = false, pending_ = false, final_sent_ = false;
};

// WaitJob: finishes at a final state or at the timeout, with the job as it is then.
class WaitReactor final : public JobFollower<WaitReactor, grpc::ServerUnaryReactor> {
 public:
  WaitReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx,
              const v1::WaitJobRequest& req, v1::Job* out)
      : JobFollower(s), out_(out) {
    JobRecord job;
    if (!Open(*ctx, req.name(), &job)) return;
    auto timeout = std::chrono::milliseconds(60000);
    if (req.has_timeout()) {
      const auto& d = req.timeout();
      if (d.seconds() < 0 || d.nanos() < 0 || d.nanos() > 999999999 || d.seconds() > 600 ||
          (d.seconds() == 600 && d.nanos() > 0)) {
        FinishOnce({StatusCode::INVALID_ARGUMENT,
                    "timeout must be between 0 and 600 s (nanos 0..999999999)"});
        return;
      }
      timeout = std::chrono::milliseconds(d.seconds() * 1000 + d.nanos() / 1000000);
    }
    Follow(job.id);
    std::weak_ptr<Link<WaitReactor>> weak = link_;
    s_.timer().RunAt(std::chrono::steady_clock::now() + timeout, [weak] {
      if (auto l = weak.lock()) l->Timeout();
    });
    OnChanged(false);
  }

  void OnChanged(bool timed_out) {
    std::lock_guard lock(mu_);
    if (finished_) return;
    std::optional<JobRecord> job;
    try {
      job = s_.store().GetJob(job_id_);
    } catch (const std::exception& e) {
      if (timed_out) FinishOnce(StoreStatus(e));
      return;  // before the timeout, the next change tries again
    }
    if (!job) return;
    if (!IsFinal(job->state) && !timed_out) return;
    *out_ = s_.ToProto(*job);
    FinishOnce(Status::OK);
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    if (!finished_) FinishOnce(Status::CANCELLED);
  }

 private:
  v1::Job* out_;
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
