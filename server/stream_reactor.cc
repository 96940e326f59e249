#include "stream_reactor.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <type_traits>

#include "block_spooler.h"
#include "call_support.h"
#include "convert.h"
#include "error_status.h"
#include "frames_file.h"
#include "mocapnoise/report/escape.h"
#include "rate_bounds.h"
#include "sequenced_reader.h"
#include "spool_file.h"
#include "stream_estimator.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;

namespace {

// A quantisation step beyond a metre is no resolution of positions in mm.
constexpr double kMaxResolutionMm = 1000;

// The header's resolution fields (validated) as the frames file keeps them.
FramesResolution ResolutionOf(const v1::StreamHeader& h) {
  using Kind = FramesResolution::Kind;
  if (h.resolution_from_values()) return {Kind::kFromValues, 0};
  if (h.resolution_mm() > 0)
    return {h.resolution_stated() ? Kind::kStated : Kind::kValue, h.resolution_mm()};
  return {};
}

// Whether any of values[0, n) is +-infinity: exponent all ones and mantissa zero, compared as
// unsigned integers of the value's width.
template <typename T>
bool AnyInfinite(const T* values, uint64_t n) {
  using Bits = std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>;
  constexpr Bits kSign = Bits{1} << (8 * sizeof(T) - 1);
  const Bits inf = std::bit_cast<Bits>(std::numeric_limits<T>::infinity());
  Bits found = 0;
  for (uint64_t i = 0; i < n; ++i) found |= Bits((std::bit_cast<Bits>(values[i]) & ~kSign) == inf);
  return found != 0;
}

// The header's own fields (not the room, labels or limits that need the service's state).
Status CheckStreamHeader(const v1::StreamHeader& h, double max_rate_hz) {
  if (!ValidId(h.request_id())) {
    return {StatusCode::INVALID_ARGUMENT,
            "header.request_id must be 1-128 characters of [A-Za-z0-9_-] (a UUID)"};
  }
  if (h.markers().empty() || h.markers().size() > kMaxStreamMarkers) {
    return {StatusCode::INVALID_ARGUMENT,
            "header.markers must name 1 to " + std::to_string(kMaxStreamMarkers) + " markers"};
  }
  // Marker names become channel names (M.x, dist(A,B)): they must be unique and nameable.
  std::set<std::string> seen;
  for (int i = 0; i < h.markers_size(); ++i) {
    const std::string& m = h.markers(i);
    const bool nameable = !m.empty() && m.size() <= kMaxMarkerNameChars &&
                          std::all_of(m.begin(), m.end(), [](char c) {
                            return static_cast<unsigned char>(c) > ' ' && c != ',' && c != '(' &&
                                   c != ')' && c != 0x7f;
                          });
    if (!nameable) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.markers[" + std::to_string(i) + "] '" + Shown(m) + "': a marker name is 1-" +
                  std::to_string(kMaxMarkerNameChars) +
                  " printable characters without spaces, ',', '(' or ')'"};
    }
    if (!seen.insert(m).second) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.markers[" + std::to_string(i) + "] '" + Shown(m) + "' names a marker twice"};
    }
  }
  if (!(h.rate_hz() >= kMinRateHz) || !(h.rate_hz() <= max_rate_hz)) {
    return {StatusCode::INVALID_ARGUMENT, "header.rate_hz must be a number of Hz from " +
                                              RateText(kMinRateHz) + " (min_rate_hz) up to " +
                                              RateText(max_rate_hz) + " (--max-rate-hz); got " +
                                              RateText(h.rate_hz())};
  }
  if (std::string why = ValidateSpec(v1::RECORDING_FORMAT_C3D, h.spec()); !why.empty()) {
    return {StatusCode::INVALID_ARGUMENT, "header: " + why};
  }
  if (!(h.resolution_mm() >= 0 && h.resolution_mm() <= kMaxResolutionMm)) {
    return {StatusCode::INVALID_ARGUMENT,
            "header.resolution_mm must be the positions' quantisation step in mm, 0 (none) to " +
                std::to_string(int(kMaxResolutionMm)) + "; got " + RateText(h.resolution_mm())};
  }
  if (h.resolution_from_values() && (h.resolution_mm() > 0 || h.resolution_stated())) {
    return {StatusCode::INVALID_ARGUMENT,
            "header: resolution_from_values takes the step from the positions; leave "
            "resolution_mm 0 and resolution_stated false with it"};
  }
  return Status::OK;
}

// What identifies a stream's request (a request id reused for another one is refused).
std::string StreamRequestHash(const v1::StreamHeader& h,
                              const std::map<std::string, std::string>& labels) {
  std::string markers;
  for (const auto& m : h.markers()) markers += m + "\n";
  // The resolution joins the hash only when set, so a stream without one hashes as before.
  const FramesResolution res = ResolutionOf(h);
  std::string resolution;
  if (res.kind != FramesResolution::Kind::kNone) {
    char exact[48];
    std::snprintf(exact, sizeof exact, "\nresolution %u %.17g", unsigned(res.kind), res.mm);
    resolution = exact;
  }
  return RequestHash("stream", h.name(), v1::RECORDING_FORMAT_C3D, h.spec(), labels,
                     h.capture_time(), markers + std::to_string(h.rate_hz()) + resolution);
}

class StreamReactor final : public SequencedReader<v1::StreamSamplesRequest> {
 public:
  StreamReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out)
      : SequencedReader(ctx, s.disk(), s.timer(), s.options().idle_timeout),
        s_(s),
        ctx_(ctx),
        out_(out),
        id_(s.Caller(*ctx)),
        ticket_(s.admission()) {
    Start(s_.OpenSubmission(id_, ticket_));
  }

 private:
  Status HandleMessage(const v1::StreamSamplesRequest& m) override {
    if (m.has_header()) return Header(m.header());
    if (m.has_frames()) return Frames(m.frames());
    return {StatusCode::INVALID_ARGUMENT, "empty message: set header or frames"};
  }

  Status HandleEnd() override { return Close(); }

  // A batch of frames is copied into memory blocks (the spooler's thread writes them): no
  // disk or store wait on gRPC's thread. The header (the job) and the close (fsync) are not.
  bool HandlesInline(const v1::StreamSamplesRequest& m) const override { return m.has_frames(); }

  Status HandleIdle() override {
    const std::string idle = IdleMessage(s_.options().idle_timeout);
    // Before the header there is no job to cancel.
    if (job_id_ == 0) return {StatusCode::DEADLINE_EXCEEDED, idle + " before sending its header"};
    AbandonLogged(idle);
    return {StatusCode::DEADLINE_EXCEEDED, idle + "; the stream's job is cancelled"};
  }

  // CancelJob (here or elsewhere), a rescue elsewhere or the server's stop ended the stream
  // (StreamBuffer::End woke the call): it ends now, also when the client sends nothing more.
  Status HandleOutsideEnd() override {
    if (job_id_ == 0 || !buffer_) return Status::OK;
    Status st = EndedStatus();
    if (!st.ok()) AbandonLogged(st.error_message());
    return st;
  }

  void OnFinish(const Status&) override { ticket_.Reset(); }

  void OnFailed(const Status& st) override {
    if (st.error_code() == StatusCode::INTERNAL || st.error_code() == StatusCode::UNAVAILABLE) {
      spdlog::error("stream job {}: {}", job_id_, report::Escaped(st.error_message()));
    }
    AbandonLogged(st.error_message());
  }

  // A stream that ends in an error leaves a cancelled job, never a half-analysed one; its stage
  // says why (the status the stream ended with).
  void AbandonLogged(const std::string& reason) {
    try {
      Abandon(reason);
    } catch (const std::exception& e) {
      spdlog::error("stream job {}: abandoning: {}", job_id_, e.what());
    }
  }
  void Abandon(const std::string& reason) {
    if (job_id_ == 0 || abandoned_) return;
    abandoned_ = true;
    buffer_->open = false;
    if (spooler_) spooler_->Stop();
    // The memory goes back to --max-streams-mb now, not when gRPC deletes the call: the other
    // open streams must not be refused for the blocks of one that was.
    buffer_->frames.Clear();
    disk_claim_.Release();
    file_.Close();
    std::error_code ec;
    fs::remove(spool_, ec);
    // GetJob of the ended job shows the frames it took in (until the end came from outside).
    meta_.frames_received = buffer_->FramesKept();
    if (buffer_->ended == StreamEnd::kServerStopping) {
      s_.store().FailReceiving(job_id_,
                               "the server stopped while the samples were streamed; stream them "
                               "again",
                               SerializeMeta(meta_));
    } else {
      s_.store().CancelReceiving(job_id_, "the stream ended: " + reason, SerializeMeta(meta_));
    }
    s_.estimator().Forget(job_id_);
    s_.events().Publish(job_id_);
  }

  Status Header(const v1::StreamHeader& h) {
    if (job_id_ != 0) return {StatusCode::INVALID_ARGUMENT, "a second header in one stream"};
    if (Status st = CheckStreamHeader(h, s_.options().max_rate_hz); !st.ok()) return st;
    auto labels = Labels(h.labels());
    if (Status st = CheckLabels(labels); !st.ok()) return st;
    std::string room;
    if (Status st = RoomFor(id_, h.room(), &room); !st.ok()) return st;
    const std::string hash = StreamRequestHash(h, labels);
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
      // A stream's job exists from its header on, so a request id seen before is either a
      // complete earlier stream (the same job, as for uploads) or one that broke or is still
      // open: streams cannot resume, and its frames must not be taken and dropped in silence.
      const JobRecord& old = outcome.job;
      if (old.state == JobState::kReceiving) {
        return {StatusCode::ABORTED, "request_id " + h.request_id() + " belongs to a stream (" +
                                         JobName(old.id) + ") that is still open"};
      }
      if (old.recording_path.empty()) {
        return {StatusCode::ALREADY_EXISTS,
                "request_id " + h.request_id() + " belongs to a stream (" + JobName(old.id) + ", " +
                    JobStateName(old.state) +
                    ") that ended before it closed; streams cannot resume: stream again with a "
                    "new request_id"};
      }
      *out_ = s_.ToProto(old);
      FinishAfterThis();  // the job exists: nothing more to read
      return Status::OK;
    }
    if (s_.options().metrics) s_.options().metrics->JobSubmitted();
    job_id_ = outcome.job.id;
    buffer_ = std::make_shared<StreamBuffer>(
        std::vector<std::string>(h.markers().begin(), h.markers().end()), h.rate_hz(),
        &s_.stream_memory(), &s_.stream_blocks());
    buffer_->wake = Waker();
    s_.estimator().Open(job_id_, buffer_);
    // Frames go to disk as their blocks fill, so closing the stream only has to fsync.
    spool_ = (fs::path(s_.options().data_dir) / "uploads" /
              ("stream-" + std::to_string(job_id_) + ".part"))
                 .string();
    if (Status st = OpenSpool([&] { file_ = SpoolFile::Create(spool_); }, "stream"); !st.ok()) {
      return st;
    }
    const std::string head =
        FramesFileHead(buffer_->markers, h.rate_hz(), 0, &frames_offset_, ResolutionOf(h));
    if (Status st = Written(file_.Append(head.data(), head.size())); !st.ok()) return st;
    spooler_ = std::make_unique<BlockSpooler>(file_, buffer_->frames, 0, NoteWritten());
    spdlog::info("job {} room={}: receiving a stream of {} marker(s) at {} Hz", job_id_, room,
                 h.markers().size(), h.rate_hz());
    s_.events().Publish(job_id_);
    return Status::OK;
  }

  // Records each block's frames in the job as they reach the disk, so that a job a stop of the
  // server ends (FAILED, "stream them again") keeps the count of frames it had stored.
  std::function<void(uint64_t)> NoteWritten() {
    return [&store = s_.store(), id = job_id_, meta = meta_](uint64_t frames) mutable {
      meta.frames_received = frames;
      try {
        store.NoteReceived(id, SerializeMeta(meta));
      } catch (const std::exception& e) {  // the count only: the frames are on disk
        spdlog::warn("stream job {}: recording its frame count: {}", id, e.what());
      }
    };
  }

  // The status of a stream ended from outside its call (StreamEnd), else OK.
  Status EndedStatus() const {
    const std::string job = JobName(job_id_);
    switch (buffer_->ended.load()) {
      case StreamEnd::kOpen:
        return Status::OK;
      case StreamEnd::kCancelled:
        return {StatusCode::CANCELLED, job +
                                           " was cancelled (CancelJob) while it was streamed; "
                                           "frames sent after that are not kept"};
      case StreamEnd::kEndedElsewhere:
        return {StatusCode::ABORTED,
                job +
                    " is no longer receiving: another server of this store ended it (this "
                    "one's lease on the stream had run out); stream the samples again"};
      case StreamEnd::kServerStopping:
        return {StatusCode::ABORTED, "mocapnoised is stopping: " + job + " is FAILED with the " +
                                         std::to_string(buffer_->FramesKept()) +
                                         " frames received; stream the samples again once it "
                                         "is back"};
    }
    return Status::OK;
  }

  // A limit that ends the stream. The status says how many frames its cancelled job took in
  // (GetJob's frames_received): those before the refused batch. The client cannot tell that
  // from what it sent, as gRPC lets it send ahead of what the server has read.
  Status LimitHit(const std::string& why) const {
    return {StatusCode::RESOURCE_EXHAUSTED,
            why + "; " + JobName(job_id_) + " is cancelled with the " + std::to_string(frames_) +
                " frames received before this batch"};
  }

  Status Written(int err) {
    if (err == 0) return Status::OK;
    const bool full = err == ENOSPC || err == EDQUOT;
    return {full ? StatusCode::RESOURCE_EXHAUSTED : StatusCode::UNAVAILABLE,
            std::string(full ? "the server's disk is full" : "the server cannot store frames") +
                " (" + std::strerror(err) + "); the stream's job is cancelled, stream again later"};
  }

  // At the close: waits for the spooler's blocks, then appends the frames after them (the
  // last block, not full) to the spool file as one more segment.
  Status WriteRest() {
    if (Status st = Written(spooler_->Finish(&frames_written_)); !st.ok()) return st;
    const FrameBlocks::View v = buffer_->frames.Snapshot();
    if (Status st = Written(AppendFrameSegments(file_, v, frames_written_, v.frames)); !st.ok()) {
      return st;
    }
    frames_written_ = v.frames;
    return Status::OK;
  }

  Status Frames(const v1::FrameBatch& b) {
    if (job_id_ == 0) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    if (Status st = EndedStatus(); !st.ok()) return st;
    if (b.positions_mm_size() > 0 && b.positions_mm_f32_size() > 0) {
      return {StatusCode::INVALID_ARGUMENT,
              "frames sets both positions_mm and positions_mm_f32; send a batch's positions in "
              "one of them"};
    }
    if (b.positions_mm_f32_size() > 0)
      return Positions(b, b.positions_mm_f32(), "positions_mm_f32");
    return Positions(b, b.positions_mm(), "positions_mm");
  }

  // A batch's positions, from whichever field carries them (double or float32).
  template <typename T>
  Status Positions(const v1::FrameBatch& b, const google::protobuf::RepeatedField<T>& values,
                   const char* field) {
    const uint64_t per_frame = 3 * buffer_->markers.size();
    const auto count = static_cast<uint64_t>(values.size());
    if (count % per_frame != 0) {
      return {StatusCode::INVALID_ARGUMENT,
              std::string("frames.") + field + " has " + std::to_string(count) +
                  " values, not a multiple of 3 x " + std::to_string(buffer_->markers.size()) +
                  " markers"};
    }
    if (b.first_frame() != frames_) {
      return {StatusCode::ABORTED, "batch starts at frame " + std::to_string(b.first_frame()) +
                                       " but " + std::to_string(frames_) + " frames were received"};
    }
    const uint64_t n = count / per_frame;
    if (frames_ + n > s_.options().max_stream_frames) {
      return LimitHit("a stream may carry at most " +
                      std::to_string(s_.options().max_stream_frames) +
                      " frames (--max-stream-frames); close it and start another");
    }
    // The server holds the positions (up to 8 bytes each: frame_blocks.h) until the stream
    // closes.
    if ((frames_ + n) * per_frame * sizeof(double) > s_.options().max_stream_bytes) {
      return LimitHit("a stream may carry at most " +
                      std::to_string(s_.options().max_stream_bytes >> 20) +
                      " MiB of positions (--max-stream-mb); close it and start another");
    }
    if (n == 0) {
      NoProgress();
      return Status::OK;
    }
    const T* v = values.data();
    // NaN marks an occlusion; infinity is an error. One pass without an early exit, on the
    // bits (integer compares vectorise, std::isinf's float compare stayed scalar: a tenth of
    // the server's time per batch); the position is looked up only when there is one.
    if (AnyInfinite(v, count)) {
      const uint64_t i =
          static_cast<uint64_t>(std::find_if(v, v + count, [](T x) { return std::isinf(x); }) - v);
      return {StatusCode::INVALID_ARGUMENT,
              std::string("frames.") + field + "[" + std::to_string(i) + "] (frame " +
                  std::to_string(frames_ + i / per_frame) +
                  ") is infinite; positions are finite mm, or NaN where occluded"};
    }
    // What the spool file will take of the frames held in memory, this batch's included.
    const uint64_t unwritten = (frames_ + n - spooler_->Written()) * per_frame * sizeof(T);
    if (Status st = disk_claim_.Claim(unwritten); !st.ok()) return LimitHit(st.error_message());
    try {
      buffer_->frames.Append(v, n);  // refused whole: none of the batch's frames are taken
    } catch (const OverLimit& e) {   // --max-streams-mb, all open streams together
      return LimitHit(e.what());
    }
    ++(std::is_same_v<T, float> ? f32_batches_ : f64_batches_);
    frames_ += n;
    buffer_->frames_received = frames_;
    // Full blocks go to disk on the spooler's thread; a failed write ends the stream at the
    // next batch or the close.
    if (Status st = Written(spooler_->Stored(frames_)); !st.ok()) return st;
    s_.estimator().Request(job_id_, buffer_);
    return Status::OK;
  }

  Status Close() {
    if (ctx_->IsCancelled()) return {StatusCode::CANCELLED, "the stream broke"};
    if (job_id_ == 0) return {StatusCode::INVALID_ARGUMENT, "the stream ended before the header"};
    if (Status st = EndedStatus(); !st.ok()) return st;  // its job is not to be queued
    if (frames_ < 3) {
      return {StatusCode::INVALID_ARGUMENT,
              "a stream needs at least 3 frames; got " + std::to_string(frames_)};
    }
    if (Status st = s_.admission().CheckDisk(); !st.ok()) return st;
    if (Status st = WriteRest(); !st.ok()) return st;
    if (Status st = Written(file_.Patch(frames_offset_, &frames_, sizeof frames_)); !st.ok()) {
      return st;
    }
    const uint64_t size = file_.size_bytes();
    fs::path path = fs::path(s_.options().data_dir) / "recordings" /
                    ("stream-" + std::to_string(job_id_) + ".mnframes");
    if (Status st = Written(file_.Commit(path.string())); !st.ok()) return st;
    disk_claim_.Release();
    meta_.frames_received = frames_;
    if (!s_.store().FinishReceiving(job_id_, path.string(), size, SerializeMeta(meta_))) {
      // Ended meanwhile (CancelJob, here or on another replica; a rescue elsewhere): its
      // recording is nobody's.
      std::error_code ec;
      fs::remove(path, ec);
      const auto job = s_.store().GetJob(job_id_);
      buffer_->End(job && job->state == JobState::kCancelled ? StreamEnd::kCancelled
                                                             : StreamEnd::kEndedElsewhere);
      return EndedStatus();
    }
    ticket_.Queued();
    buffer_->open = false;
    s_.estimator().Forget(job_id_);
    s_.pool().Wake();
    s_.events().Publish(job_id_);
    if (auto job = s_.store().GetJob(job_id_)) *out_ = s_.ToProto(*job);
    spdlog::info("job {}: stream closed after {} frames ({} batches float32, {} double), queued",
                 job_id_, frames_, f32_batches_, f64_batches_);
    return Status::OK;
  }

  NoiseAnalysisServiceImpl& s_;
  grpc::CallbackServerContext* ctx_;
  v1::Job* out_;
  Identity id_;
  AdmissionTicket ticket_;
  StreamDiskClaim disk_claim_{s_.admission()};
  // Only the disk task touches these (one at a time); the idle check runs while none does.
  JobMeta meta_;
  int64_t job_id_ = 0;
  uint64_t frames_ = 0, frames_written_ = 0, frames_offset_ = 0;
  uint64_t f32_batches_ = 0, f64_batches_ = 0;  // batches with frames, by field (the log)
  std::shared_ptr<StreamBuffer> buffer_;
  std::string spool_;
  SpoolFile file_;
  std::unique_ptr<BlockSpooler> spooler_;  // writes file_ until WriteRest or Abandon
  bool abandoned_ = false;
};

}  // namespace

grpc::ServerReadReactor<v1::StreamSamplesRequest>* NewStreamReactor(
    NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out) {
  return new StreamReactor(s, ctx, out);
}

}  // namespace mocapnoise::server
