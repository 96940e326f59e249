#include "stream_reactor.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "call_support.h"
#include "convert.h"
#include "frames_file.h"
#include "mocapnoise/report/escape.h"
#include "stream_estimator.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;

namespace {

class StreamReactor final : public grpc::ServerReadReactor<v1::StreamSamplesRequest> {
 public:
  StreamReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out)
      : s_(s), ctx_(ctx), out_(out), id_(s.Caller(*ctx)), ticket_(s.admission()) {
    std::lock_guard lock(mu_);
    Status open;
    if (!id_.submit) {
      Done({StatusCode::PERMISSION_DENIED, "this token lacks the 'submit' role"});
    } else if (s_.draining()) {
      Done({StatusCode::UNAVAILABLE, "the server is shutting down; retry after it restarts"});
    } else if (open = ticket_.Open(); !open.ok()) {
      Done(open);
    } else {
      idle_ = std::make_shared<ReactorRef<StreamReactor>>(this);
      last_message_ = std::chrono::steady_clock::now();
      ScheduleIdleCheck();
      StartRead(&req_);
    }
  }

  void OnIdleCheck() {
    std::lock_guard lock(mu_);
    if (finished_) return;
    if (std::chrono::steady_clock::now() - last_message_ < s_.options().idle_timeout) {
      ScheduleIdleCheck();
      return;
    }
    Status st{StatusCode::DEADLINE_EXCEEDED,
              IdleMessage(s_.options().idle_timeout) + "; the stream's job is cancelled"};
    try {
      Abandon();
    } catch (const std::exception& e) {
      spdlog::error("stream job {}: {}", job_id_, e.what());
    }
    Done(st);
  }

  void OnReadDone(bool ok) override {
    std::lock_guard lock(mu_);
    if (finished_) return;
    last_message_ = std::chrono::steady_clock::now();
    Status st;
    try {
      st = ok ? Handle() : Close();
    } catch (const StoreError& e) {
      spdlog::error("stream job {}: {}", job_id_, e.what());
      st = StoreStatus(e);
    } catch (const std::exception& e) {
      spdlog::error("stream job {}: {}", job_id_, e.what());
      st = {StatusCode::INTERNAL, std::string("stream failed: ") + e.what()};
    }
    if (finished_) return;
    if (!st.ok()) {
      try {
        Abandon();
      } catch (const std::exception& e) {
        spdlog::error("stream job {}: abandoning: {}", job_id_, e.what());
      }
      Done(st);
      return;
    }
    StartRead(&req_);
  }

  void OnDone() override {
    if (idle_) idle_->Clear();
    delete this;
  }

 private:
  void ScheduleIdleCheck() {
    server::ScheduleIdleCheck(s_.timer(), idle_, last_message_, s_.options().idle_timeout);
  }

  void Done(const Status& st) {
    finished_ = true;
    Finish(st);
  }

  // A stream that ends in an error leaves a cancelled job, never a half-analysed one.
  void Abandon() {
    if (job_id_ == 0) return;
    buffer_->open = false;
    s_.store().RequestCancel(job_id_);
    s_.estimator().Forget(job_id_);
    s_.events().Publish(job_id_);
  }

  Status Handle() {
    if (req_.has_header()) return Header(req_.header());
    if (req_.has_frames()) return Frames(req_.frames());
    return {StatusCode::INVALID_ARGUMENT, "empty message: set header or frames"};
  }

  Status Header(const v1::StreamHeader& h) {
    if (job_id_ != 0) return {StatusCode::INVALID_ARGUMENT, "a second header in one stream"};
    if (!ValidId(h.request_id())) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.request_id must be 1-128 characters of [A-Za-z0-9_-] (a UUID)"};
    }
    if (h.markers().empty() || h.markers().size() > 1000) {
      return {StatusCode::INVALID_ARGUMENT, "header.markers must name 1 to 1000 markers"};
    }
    if (!(h.rate_hz() > 0) || !(h.rate_hz() <= s_.options().max_rate_hz)) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.rate_hz must be a positive number of Hz up to " +
                  std::to_string(s_.options().max_rate_hz) + " (--max-rate-hz); got " +
                  std::to_string(h.rate_hz())};
    }
    if (std::string why = ValidateSpec(v1::RECORDING_FORMAT_C3D, h.spec()); !why.empty()) {
      return {StatusCode::INVALID_ARGUMENT, "header: " + why};
    }
    auto labels = Labels(h.labels());
    if (Status st = CheckLabels(labels); !st.ok()) return st;
    std::string room;
    if (Status st = RoomFor(id_, h.room(), &room); !st.ok()) return st;
    std::string markers;
    for (const auto& m : h.markers()) markers += m + "\n";
    std::string hash = RequestHash("stream", h.name(), v1::RECORDING_FORMAT_C3D, h.spec(), labels,
                                   h.capture_time(), markers + std::to_string(h.rate_hz()));
    if (Status st = ticket_.Admit(room, "", s_.store().QueuedCount()); !st.ok()) return st;
    meta_.file_name = h.name().empty() ? "stream" : h.name();
    meta_.format = v1::RECORDING_FORMAT_FRAMES;
    meta_.spec = h.spec();
    meta_.capture_time = h.capture_time();
    NewJob nj;
    nj.job.room = room;
    nj.job.request_id = h.request_id();
    nj.job.request_hash = hash;
    nj.job.state = JobState::kReceiving;
    nj.job.labels = labels;
    nj.job.meta = SerializeMeta(meta_);
    CreateOutcome outcome = s_.store().CreateJob(nj);
    if (outcome.conflict) {
      return {StatusCode::ALREADY_EXISTS, "request_id " + h.request_id() +
                                              " was used for a different request (" +
                                              JobName(outcome.job.id) + ")"};
    }
    if (!outcome.created) {
      *out_ = s_.ToProto(outcome.job);
      Done(Status::OK);
      return Status::OK;
    }
    if (s_.options().metrics) s_.options().metrics->JobSubmitted();
    job_id_ = outcome.job.id;
    buffer_ = std::make_shared<StreamBuffer>();
    buffer_->markers.assign(h.markers().begin(), h.markers().end());
    buffer_->rate_hz = h.rate_hz();
    spdlog::info("job {} room={}: receiving a stream of {} marker(s) at {} Hz", job_id_, room,
                 h.markers().size(), h.rate_hz());
    s_.events().Publish(job_id_);
    return Status::OK;
  }

  Status Frames(const v1::FrameBatch& b) {
    if (job_id_ == 0) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    const uint64_t per_frame = 3 * buffer_->markers.size();
    if (b.positions_mm_size() % per_frame != 0) {
      return {StatusCode::INVALID_ARGUMENT,
              "frames.positions_mm has " + std::to_string(b.positions_mm_size()) +
                  " values, not a multiple of 3 x " + std::to_string(buffer_->markers.size()) +
                  " markers"};
    }
    if (b.first_frame() != frames_) {
      return {StatusCode::ABORTED, "batch starts at frame " + std::to_string(b.first_frame()) +
                                       " but " + std::to_string(frames_) + " frames were received"};
    }
    uint64_t n = b.positions_mm_size() / per_frame;
    if (frames_ + n > s_.options().max_stream_frames) {
      return {StatusCode::RESOURCE_EXHAUSTED, "a stream may carry at most " +
                                                  std::to_string(s_.options().max_stream_frames) +
                                                  " frames"};
    }
    // The server holds the positions (8 bytes each) until the stream closes.
    if ((frames_ + n) * per_frame * sizeof(double) > s_.options().max_stream_bytes) {
      return {StatusCode::RESOURCE_EXHAUSTED,
              "a stream may carry at most " + std::to_string(s_.options().max_stream_bytes >> 20) +
                  " MiB of positions (--max-stream-mb); close it and start another"};
    }
    {
      std::lock_guard lock(buffer_->mu);
      buffer_->positions_mm.insert(buffer_->positions_mm.end(), b.positions_mm().begin(),
                                   b.positions_mm().end());
      buffer_->frames += n;
    }
    frames_ += n;
    s_.estimator().Request(job_id_, buffer_);
    return Status::OK;
  }

  Status Close() {
    if (ctx_->IsCancelled()) {
      Abandon();
      Done({StatusCode::CANCELLED, "the stream broke"});
      return Status::OK;
    }
    if (job_id_ == 0) return {StatusCode::INVALID_ARGUMENT, "the stream ended before the header"};
    if (frames_ < 3) {
      return {StatusCode::INVALID_ARGUMENT,
              "a stream needs at least 3 frames; got " + std::to_string(frames_)};
    }
    if (Status st = s_.admission().CheckDisk(); !st.ok()) return st;
    fs::path dir = fs::path(s_.options().data_dir) / "recordings";
    fs::path path = dir / ("stream-" + std::to_string(job_id_) + ".mnframes");
    uint64_t size = 0;
    try {
      std::lock_guard lock(buffer_->mu);
      WriteFramesFile(path.string(), buffer_->markers, buffer_->rate_hz, buffer_->positions_mm,
                      buffer_->frames);
      size = fs::file_size(path);
    } catch (const std::exception& e) {
      spdlog::error("job {}: {}", job_id_, e.what());
      std::error_code ec;
      fs::remove(path, ec);
      return {StatusCode::UNAVAILABLE,
              "the server could not store the frames (disk full?); stream again later"};
    }
    SyncDir(dir);
    meta_.frames_received = frames_;
    s_.store().FinishReceiving(job_id_, path.string(), size, SerializeMeta(meta_));
    ticket_.Queued();
    buffer_->open = false;
    s_.estimator().Forget(job_id_);
    s_.pool().Wake();
    s_.events().Publish(job_id_);
    if (auto job = s_.store().GetJob(job_id_)) *out_ = s_.ToProto(*job);
    spdlog::info("job {}: stream closed after {} frames, queued", job_id_, frames_);
    Done(Status::OK);
    return Status::OK;
  }

  NoiseAnalysisServiceImpl& s_;
  grpc::CallbackServerContext* ctx_;
  v1::Job* out_;
  Identity id_;
  AdmissionTicket ticket_;
  std::mutex mu_;  // OnReadDone against the idle check on the timer thread
  std::shared_ptr<ReactorRef<StreamReactor>> idle_;
  std::chrono::steady_clock::time_point last_message_;
  v1::StreamSamplesRequest req_;
  JobMeta meta_;
  int64_t job_id_ = 0;
  uint64_t frames_ = 0;
  std::shared_ptr<StreamBuffer> buffer_;
  bool finished_ = false;
};

}  // namespace

grpc::ServerReadReactor<v1::StreamSamplesRequest>* NewStreamReactor(
    NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out) {
  return new StreamReactor(s, ctx, out);
}

}  // namespace mocapnoise::server
