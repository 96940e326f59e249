#include "service.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "auth.h"
#include "convert.h"
#include "digest.h"
#include "frames_file.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/io.h"
#include "mocapnoise/report/escape.h"
#include "thread_priority.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;
using grpc::Status;
using grpc::StatusCode;

namespace {

constexpr size_t kMaxChunkBytes = size_t{1} << 20;

std::string UploadKey(const std::string& room, const std::string& upload_id) {
  return room + "/" + upload_id;
}

bool ValidId(const std::string& id) {
  if (id.empty() || id.size() > 128) return false;
  for (char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

// fsync of a directory makes a rename in it durable.
void SyncDir(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

int64_t Count(const std::map<std::string, int64_t>& counts, const char* state) {
  auto it = counts.find(state);
  return it == counts.end() ? 0 : it->second;
}

std::map<std::string, std::string> Labels(
    const google::protobuf::Map<std::string, std::string>& m) {
  return {m.begin(), m.end()};
}

Status CheckLabels(const std::map<std::string, std::string>& labels) {
  if (labels.size() > 64) return {StatusCode::INVALID_ARGUMENT, "at most 64 labels"};
  for (const auto& [k, v] : labels) {
    if (k.empty() || k.size() > 64 || k.find('=') != std::string::npos || v.size() > 256) {
      return {StatusCode::INVALID_ARGUMENT,
              "label '" + report::Escaped(k) +
                  "': keys are 1-64 characters without '=', values at most 256"};
    }
  }
  return Status::OK;
}

// The room a create call acts for: the token's room, or (admin / auth off) the one asked for.
Status RoomFor(const Identity& id, const std::string& asked, std::string* room) {
  if (!asked.empty() && !ValidId(asked)) {
    return {StatusCode::INVALID_ARGUMENT, "room must be 1-128 characters of [A-Za-z0-9_-], got " +
                                              std::to_string(asked.size()) + " characters"};
  }
  if (!id.authenticated) {
    *room = asked.empty() ? "default" : asked;
    return Status::OK;
  }
  if (asked.empty() || asked == id.room) {
    *room = id.room;
    return Status::OK;
  }
  if (id.admin) {
    *room = asked;
    return Status::OK;
  }
  return {StatusCode::PERMISSION_DENIED,
          "this token belongs to room '" + id.room + "' and cannot act for room '" + asked + "'"};
}

// A reactor as seen from another thread (the event hub, the timer) without keeping it alive:
// the reactor clears it in OnDone, after which calls fall on the floor.
template <typename Reactor>
class ReactorRef {
 public:
  explicit ReactorRef(Reactor* r) : reactor_(r) {}
  template <typename F>
  void With(F f) {
    std::lock_guard lock(mu_);
    if (reactor_) f(*reactor_);
  }
  void Clear() {
    std::lock_guard lock(mu_);
    reactor_ = nullptr;
  }

 private:
  std::mutex mu_;
  Reactor* reactor_;
};

// Links a watching reactor to the event hub (which keeps weak references).
template <typename Reactor>
class Link final : public JobListener, public ReactorRef<Reactor> {
 public:
  using ReactorRef<Reactor>::ReactorRef;
  void Notify() override {
    this->With([](Reactor& r) { r.OnChanged(false); });
  }
  void Timeout() {
    this->With([](Reactor& r) { r.OnChanged(true); });
  }
};

// Store failures become codes a client can act on: a full disk is RESOURCE_EXHAUSTED, anything
// else (a PostgreSQL blip, a locked file) UNAVAILABLE; neither is the caller's fault.
Status StoreStatus(const std::exception& e) {
  const std::string what = e.what();
  if (IsDiskFull(e)) {
    return {StatusCode::RESOURCE_EXHAUSTED,
            "the server's disk is full; retry once space is freed (reads still work)"};
  }
  return {StatusCode::UNAVAILABLE, "the job store is unavailable (" + what + "); retry"};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Running estimates of open streams, computed on one background thread.

struct StreamBuffer {
  std::mutex mu;
  std::vector<std::string> markers;
  double rate_hz = 0;
  std::vector<double> positions_mm;  // frame-major x,y,z per marker
  uint64_t frames = 0;
  std::atomic<bool> open{true};  // false once the stream ended: no more running estimates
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
    {
      std::lock_guard lock(mu_);
      auto now = std::chrono::steady_clock::now();
      auto nb = not_before_.find(job_id);
      auto due = nb == not_before_.end() ? now : std::max(now, nb->second);
      pending_.try_emplace(job_id, Pending{std::move(buffer), due});
    }
    cv_.notify_all();
  }
  void Forget(int64_t job_id) {
    std::lock_guard lock(mu_);
    pending_.erase(job_id);
    estimates_.erase(job_id);
    not_before_.erase(job_id);
  }
  std::vector<v1::RunningEstimate> Get(int64_t job_id) {
    std::lock_guard lock(mu_);
    auto it = estimates_.find(job_id);
    return it == estimates_.end() ? std::vector<v1::RunningEstimate>{} : it->second;
  }

  static Recording Snapshot(StreamBuffer& b) {
    std::lock_guard lock(b.mu);
    Recording rec = FramesToRecording(b.markers, b.rate_hz, b.positions_mm.data(), b.frames);
    rec.path = rec.format = "stream";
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
  bool stop_ = false;
  std::thread thread_;
};

// ---------------------------------------------------------------------------------------------

NoiseAnalysisServiceImpl::NoiseAnalysisServiceImpl(JobStore& store, JobEvents& events,
                                                   WorkerPool& pool, Timer& timer,
                                                   ServiceOptions options)
    : store_(store),
      events_(events),
      pool_(pool),
      timer_(timer),
      options_(std::move(options)),
      estimator_(std::make_unique<StreamEstimator>(events)),
      admission_(AdmissionLimits{options_.max_uploads, options_.max_uploads_per_room,
                                 options_.min_free_disk_bytes, options_.max_queued,
                                 options_.data_dir}) {
  fs::create_directories(fs::path(options_.data_dir) / "uploads");
  fs::create_directories(fs::path(options_.data_dir) / "recordings");
}

NoiseAnalysisServiceImpl::~NoiseAnalysisServiceImpl() = default;

void NoiseAnalysisServiceImpl::SweepSpool(std::chrono::seconds min_age) {
  std::set<std::string> keep;
  for (const UploadRecord& u : store_.ListUploads()) {
    if (u.job_id == 0) keep.insert(fs::path(u.spool_path).lexically_normal().string());
  }
  for (const std::string& p : store_.RecordingPaths()) keep.insert(fs::path(p).lexically_normal());
  int removed = 0;
  for (const char* sub : {"uploads", "recordings"}) {
    for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / sub)) {
      std::error_code age_ec;
      auto age = fs::file_time_type::clock::now() - fs::last_write_time(e.path(), age_ec);
      if (age_ec || age < min_age) continue;
      if (!keep.count(e.path().lexically_normal().string())) {
        std::error_code ec;
        fs::remove(e.path(), ec);
        ++removed;
      }
    }
  }
  if (removed) spdlog::info("removed {} spool file(s) that no upload or job refers to", removed);
}

int NoiseAnalysisServiceImpl::ExpireUploads() {
  auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                    std::chrono::system_clock::now().time_since_epoch())
                    .count();
  int expired = 0;
  for (const UploadRecord& u : store_.ListUploads()) {
    if (u.job_id != 0 || now_ms - u.create_ms < options_.upload_ttl_s * 1000) continue;
    std::error_code ec;
    fs::remove(u.spool_path, ec);
    store_.DeleteUpload(u.upload_id);
    ++expired;
  }
  if (expired)
    spdlog::info("expired {} upload(s) unfinished after {} s", expired, options_.upload_ttl_s);
  return expired;
}

v1::Job NoiseAnalysisServiceImpl::ToProto(const JobRecord& job) {
  v1::Job j = JobToProto(job);
  for (auto& e : estimator_->Get(job.id)) *j.add_running_estimates() = std::move(e);
  return j;
}

Status NoiseAnalysisServiceImpl::Visible(const grpc::CallbackServerContext& ctx,
                                         const std::string& name, JobRecord* job,
                                         bool need_submit) {
  Identity id = Caller(ctx);
  if (need_submit ? !id.submit : !id.read) {
    return {StatusCode::PERMISSION_DENIED,
            std::string("this token lacks the '") + (need_submit ? "submit" : "read") + "' role"};
  }
  int64_t job_id = ParseJobName(name);
  if (job_id == 0) {
    return {StatusCode::INVALID_ARGUMENT, "job name must be 'jobs/{id}', got '" + name + "'"};
  }
  auto found = store_.GetJob(job_id);
  if (!found || (id.authenticated && !id.admin && found->room != id.room)) {
    return {StatusCode::NOT_FOUND, name + " does not exist"};
  }
  *job = std::move(*found);
  return Status::OK;
}

// ---------------------------------------------------------------------------------------------
// UploadRecording: header, chunks, trailer.

namespace {

class UploadReactor final : public grpc::ServerReadReactor<v1::UploadRecordingRequest> {
 public:
  UploadReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out)
      : s_(s), ctx_(ctx), out_(out), id_(s.Caller(*ctx)), ticket_(s.admission()) {
    std::lock_guard lock(mu_);
    Status open;
    if (!id_.submit) {
      Done({StatusCode::PERMISSION_DENIED, "this token lacks the 'submit' role"});
    } else if (s_.draining()) {
      Done({StatusCode::UNAVAILABLE,
            "the server is shutting down; retry on another replica or "
            "after it restarts"});
    } else if (open = ticket_.Open(); !open.ok()) {
      Done(open);
    } else {
      idle_ = std::make_shared<ReactorRef<UploadReactor>>(this);
      last_message_ = std::chrono::steady_clock::now();
      ScheduleIdleCheck();
      StartRead(&req_);
    }
  }

  // On the timer thread: ends a call that has sent nothing for idle_timeout_s. Its committed
  // bytes stay for resuming.
  void OnIdleCheck() {
    std::lock_guard lock(mu_);
    if (finished_) return;
    const auto idle = std::chrono::steady_clock::now() - last_message_;
    if (busy_ || idle < s_.options().idle_timeout) {
      ScheduleIdleCheck();
      return;
    }
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    Done({StatusCode::DEADLINE_EXCEEDED,
          "no message for " + std::to_string(s_.options().idle_timeout.count() / 1000.0) +
              " s (--idle-timeout-s); " + std::to_string(committed_) +
              " bytes are kept: resume from there (GetUpload)"});
  }

  void OnReadDone(bool ok) override {
    std::lock_guard lock(mu_);
    if (finished_) return;
    last_message_ = std::chrono::steady_clock::now();
    if (!ok && trailer_done_) {  // the client's half-close after the trailer: all read
      Done(Status::OK);
      return;
    }
    if (!ok) {
      Done({StatusCode::INVALID_ARGUMENT,
            got_header_ ? "the stream ended before the trailer; " + std::to_string(committed_) +
                              " bytes are kept: resume from there (GetUpload)"
                        : std::string("the stream ended before the header")});
      return;
    }
    if (trailer_done_) {  // the job exists; anything after the trailer is ignored
      StartRead(&req_);
      return;
    }
    // Hashing, writing, fsync and the store run on the service's disk threads: gRPC's
    // threads stay free for status queries. The next read starts when this part is done.
    busy_ = true;
    s_.disk().Post([this] { HandleOffThread(); });
  }

  void OnDone() override {
    if (idle_) idle_->Clear();
    bool last;
    {
      std::lock_guard lock(mu_);
      done_ = true;
      last = !busy_;
    }
    if (last) delete this;  // else the disk task still running deletes it
  }

 private:
  ~UploadReactor() override {
    if (fd_ >= 0) ::close(fd_);
  }

  void HandleOffThread() {
    bool last = false;
    {
      std::lock_guard lock(mu_);
      Status st;
      try {
        st = Handle();
      } catch (const StoreError& e) {
        spdlog::error("upload {}: {}", upload_id_, e.what());
        st = StoreStatus(e);
      } catch (const std::exception& e) {
        spdlog::error("upload {}: {}", upload_id_, e.what());
        st = {StatusCode::INTERNAL, std::string("upload failed: ") + e.what()};
      }
      busy_ = false;
      last_message_ = std::chrono::steady_clock::now();
      if (!finished_) {
        if (st.ok()) {
          StartRead(&req_);
        } else {
          Done(st);
        }
      }
      last = done_;
    }
    if (last) delete this;
  }

  void ScheduleIdleCheck() {
    std::weak_ptr<ReactorRef<UploadReactor>> weak = idle_;
    // Never in the past: while a disk task runs the call is not idle, and is asked again later.
    const auto when = std::max(last_message_ + s_.options().idle_timeout,
                               std::chrono::steady_clock::now() + std::chrono::milliseconds(100));
    s_.timer().RunAt(when, [weak] {
      if (auto l = weak.lock()) l->With([](auto& r) { r.OnIdleCheck(); });
    });
  }

  void Done(const Status& st) {
    finished_ = true;
    if (!st.ok() && !upload_id_.empty()) {
      spdlog::info("upload {} room={}: {} ({})", upload_id_, room_.empty() ? id_.room : room_,
                   report::Escaped(st.error_message()), static_cast<int>(st.error_code()));
    }
    Finish(st);
  }

  // Forgets the upload entirely (its bytes cannot become a job).
  void Discard() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    std::error_code ec;
    fs::remove(spool_, ec);
    s_.store().DeleteUpload(key_);
  }

  Status Handle() {
    switch (req_.part_case()) {
      case v1::UploadRecordingRequest::kHeader:
        return Header(req_.header());
      case v1::UploadRecordingRequest::kChunk:
        return Chunk(req_.chunk());
      case v1::UploadRecordingRequest::kTrailer:
        return Trailer(req_.trailer());
      default:
        return {StatusCode::INVALID_ARGUMENT, "empty message: set header, chunk or trailer"};
    }
  }

  Status Header(const v1::UploadHeader& h) {
    if (got_header_) return {StatusCode::INVALID_ARGUMENT, "a second header in one upload"};
    got_header_ = true;
    if (!ValidId(h.upload_id())) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.upload_id must be 1-128 characters of [A-Za-z0-9_-] (a UUID)"};
    }
    upload_id_ = h.upload_id();
    if (!ValidId(h.request_id())) {
      return {StatusCode::INVALID_ARGUMENT,
              "header.request_id must be 1-128 characters of [A-Za-z0-9_-] (a UUID)"};
    }
    if (h.file_name().empty() || h.file_name().size() > 255) {
      return {StatusCode::INVALID_ARGUMENT, "header.file_name must be 1-255 characters"};
    }

    if (std::string why = ValidateSpec(h.format(), h.spec()); !why.empty()) {
      return {StatusCode::INVALID_ARGUMENT, "header: " + why};
    }
    auto labels = Labels(h.labels());
    if (Status st = CheckLabels(labels); !st.ok()) return st;
    if (Status st = RoomFor(id_, h.room(), &room_); !st.ok()) return st;
    if (h.expected_size_bytes() > s_.options().max_upload_bytes) {
      return {StatusCode::RESOURCE_EXHAUSTED,
              "the file is " + std::to_string(h.expected_size_bytes()) +
                  " bytes; this server accepts at most " +
                  std::to_string(s_.options().max_upload_bytes) + " (--max-upload-mb)"};
    }
    // The request is the options and the bytes: the trailer adds the file's SHA-256, so a
    // request_id reused for another file is ALREADY_EXISTS (a retry of the same file resends
    // it and gets the same job).
    hash_ =
        RequestHash("upload", h.file_name(), h.format(), h.spec(), labels, h.capture_time(), "");
    header_ = h;

    // Upload ids are the client's, unique within a room: key and spool name carry the room.
    key_ = UploadKey(room_, upload_id_);
    if (Status st = ticket_.Admit(room_, key_, s_.store().QueuedCount()); !st.ok()) return st;
    spool_ =
        (fs::path(s_.options().data_dir) / "uploads" / (Sha256Hex(key_).substr(0, 32) + ".part"))
            .string();
    sha_ = std::make_unique<Sha256>();
    if (auto up = s_.store().GetUpload(key_)) {
      v1::UploadHeader old;
      old.ParseFromString(up->header);
      if (RequestHash("upload", old.file_name(), old.format(), old.spec(), Labels(old.labels()),
                      old.capture_time(), "") != hash_ ||
          old.request_id() != h.request_id()) {
        return {StatusCode::ALREADY_EXISTS, "upload_id " + upload_id_ +
                                                " belongs to a different upload; use a new "
                                                "upload_id"};
      }
      if (up->job_id != 0) {
        auto job = s_.store().GetJob(up->job_id);
        if (job) *out_ = s_.ToProto(*job);
        Done(Status::OK);
        return Status::OK;
      }
      // Resume: keep the committed bytes and hash them again.
      fd_ = ::open(spool_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
      if (fd_ < 0) return {StatusCode::INTERNAL, "cannot reopen the spool file of " + upload_id_};
      std::vector<char> buf(size_t{1} << 20);
      ssize_t n;
      while ((n = ::read(fd_, buf.data(), buf.size())) > 0) {
        sha_->Update(buf.data(), static_cast<size_t>(n));
        committed_ += static_cast<uint64_t>(n);
      }
      spdlog::info("upload {} room={}: resuming at byte {}", upload_id_, room_, committed_);
      return Status::OK;
    }
    UploadRecord rec;
    rec.upload_id = key_;
    rec.room = room_;
    rec.header = h.SerializeAsString();
    rec.spool_path = spool_;
    s_.store().PutUpload(rec);
    fd_ = ::open(spool_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
    if (fd_ < 0) return {StatusCode::INTERNAL, "cannot create a spool file in the data directory"};
    return Status::OK;
  }

  Status Chunk(const v1::UploadChunk& c) {
    if (!got_header_) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    if (c.data().size() > kMaxChunkBytes) {
      return {StatusCode::INVALID_ARGUMENT, "chunks carry at most 1 MiB; this one has " +
                                                std::to_string(c.data().size()) + " bytes"};
    }
    if (c.offset_bytes() > committed_) {
      return {StatusCode::ABORTED, "chunk at byte " + std::to_string(c.offset_bytes()) +
                                       " but only " + std::to_string(committed_) +
                                       " bytes are committed: send from byte " +
                                       std::to_string(committed_)};
    }
    uint64_t skip = committed_ - c.offset_bytes();  // already have these (a resend)
    if (skip >= c.data().size()) return Status::OK;
    const char* p = c.data().data() + skip;
    size_t n = c.data().size() - skip;
    if (committed_ + n > s_.options().max_upload_bytes) {
      Discard();
      return {StatusCode::RESOURCE_EXHAUSTED, "the upload exceeds the server's limit of " +
                                                  std::to_string(s_.options().max_upload_bytes) +
                                                  " bytes (--max-upload-mb)"};
    }
    if (Status st = s_.admission().CheckDisk(); !st.ok()) {
      Discard();  // the partial file would hold the space the store needs
      return st;
    }
    while (n > 0) {
      ssize_t w = ::write(fd_, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        const bool full = errno == ENOSPC || errno == EDQUOT;
        Discard();
        return {full ? StatusCode::RESOURCE_EXHAUSTED : StatusCode::UNAVAILABLE,
                full ? std::string("the server's disk is full; the upload was discarded, send "
                                   "it again once space is freed")
                     : std::string("the server cannot write to its data directory (") +
                           std::strerror(errno) + "); retry later"};
      }
      sha_->Update(p, static_cast<size_t>(w));
      committed_ += static_cast<uint64_t>(w);
      if (s_.options().metrics) s_.options().metrics->UploadBytes(static_cast<uint64_t>(w));
      p += w;
      n -= static_cast<size_t>(w);
    }
    return Status::OK;
  }

  Status Trailer(const v1::UploadTrailer& t) {
    if (!got_header_) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    if (t.total_size_bytes() != committed_) {
      return {StatusCode::INVALID_ARGUMENT,
              "the trailer says " + std::to_string(t.total_size_bytes()) + " bytes but " +
                  std::to_string(committed_) + " arrived; resume from byte " +
                  std::to_string(committed_)};
    }
    std::string actual = sha_->HexDigest();
    if (t.sha256_hex() != actual) {
      Discard();
      return {StatusCode::INVALID_ARGUMENT, "checksum mismatch: the bytes received hash to " +
                                                actual + ", the trailer says '" + t.sha256_hex() +
                                                "'; the upload was discarded, send it again"};
    }
    if (committed_ == 0) {
      Discard();
      return {StatusCode::INVALID_ARGUMENT, "the file is empty"};
    }
    if (::fsync(fd_) != 0) {
      Discard();
      return {StatusCode::UNAVAILABLE,
              "the server could not store the upload (fsync: " + std::string(std::strerror(errno)) +
                  "); it was discarded, send it again"};
    }
    ::close(fd_);
    fd_ = -1;
    fs::path dir = fs::path(s_.options().data_dir) / "recordings";
    fs::path final_path =
        dir / (fs::path(spool_).stem().string() + SafeExtension(header_.file_name()));
    fs::rename(spool_, final_path);
    SyncDir(dir);
    SyncDir(fs::path(spool_).parent_path());

    JobMeta meta;
    meta.file_name = header_.file_name();
    meta.format = header_.format();
    meta.spec = header_.spec();
    meta.capture_time = header_.capture_time();
    NewJob nj;
    nj.job.room = room_;
    nj.job.request_id = header_.request_id();
    nj.job.request_hash =
        RequestHash("upload", header_.file_name(), header_.format(), header_.spec(),
                    Labels(header_.labels()), header_.capture_time(), actual);
    nj.job.state = JobState::kQueued;
    nj.job.recording_path = final_path.string();
    nj.job.size_bytes = committed_;
    nj.job.labels = Labels(header_.labels());
    nj.job.meta = SerializeMeta(meta);
    nj.link_upload_id = key_;
    CreateOutcome outcome = s_.store().CreateJob(nj);
    ticket_.Queued();
    if (!outcome.created) {  // these bytes become no job: keep neither them nor the upload
      std::error_code ec;
      fs::remove(final_path, ec);
      s_.store().DeleteUpload(key_);
    }
    if (outcome.conflict) {
      return {StatusCode::ALREADY_EXISTS,
              "request_id " + header_.request_id() + " was used for a different request (" +
                  JobName(outcome.job.id) +
                  ": another file or other options); use a new request_id"};
    }
    if (outcome.created && s_.options().metrics) s_.options().metrics->JobSubmitted();
    spdlog::info("job {} room={}: queued {} ({} bytes, upload {})", outcome.job.id, room_,
                 report::Escaped(header_.file_name()), committed_, upload_id_);
    s_.pool().Wake();
    s_.events().Publish(outcome.job.id);
    *out_ = s_.ToProto(outcome.job);
    // Finish after the client's half-close ("read until ok=false"), so the call completes
    // on both sides and shutdown does not wait for it.
    trailer_done_ = true;
    return Status::OK;
  }

  NoiseAnalysisServiceImpl& s_;
  grpc::CallbackServerContext* ctx_;
  v1::Job* out_;
  Identity id_;
  AdmissionTicket ticket_;
  std::mutex mu_;      // reads, the disk task and the idle check on the timer thread
  bool busy_ = false;  // a disk task for this call is queued or running
  bool done_ = false;  // OnDone ran: the last of OnDone and the disk task deletes
  std::shared_ptr<ReactorRef<UploadReactor>> idle_;
  std::chrono::steady_clock::time_point last_message_;
  v1::UploadRecordingRequest req_;
  v1::UploadHeader header_;
  bool got_header_ = false, trailer_done_ = false, finished_ = false;
  std::string upload_id_, key_, room_, hash_, spool_;
  int fd_ = -1;
  std::unique_ptr<Sha256> sha_;
  uint64_t committed_ = 0;
};

// ---------------------------------------------------------------------------------------------
// StreamSamples: header, frame batches; the job is queued when the client closes the stream.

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
              "no message for " + std::to_string(s_.options().idle_timeout.count() / 1000.0) +
                  " s (--idle-timeout-s); the stream's job is cancelled"};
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
    std::weak_ptr<ReactorRef<StreamReactor>> weak = idle_;
    // Never in the past: while a disk task runs the call is not idle, and is asked again later.
    const auto when = std::max(last_message_ + s_.options().idle_timeout,
                               std::chrono::steady_clock::now() + std::chrono::milliseconds(100));
    s_.timer().RunAt(when, [weak] {
      if (auto l = weak.lock()) l->With([](auto& r) { r.OnIdleCheck(); });
    });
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

// ---------------------------------------------------------------------------------------------
// WatchJob: the job now, then coalesced changes, until a final state.

class WatchReactor final : public grpc::ServerWriteReactor<v1::JobEvent> {
 public:
  WatchReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx,
               const std::string& name)
      : s_(s) {
    JobRecord job;
    Status st;
    try {
      st = s_.Visible(*ctx, name, &job);
    } catch (const std::exception& e) {
      st = StoreStatus(e);
    }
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
    Status st;
    try {
      st = s_.Visible(*ctx, req.name(), &job);
    } catch (const std::exception& e) {
      st = StoreStatus(e);
    }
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

// Runs a unary handler's body on gRPC's thread: a store failure becomes UNAVAILABLE or
// RESOURCE_EXHAUSTED for the caller instead of an exception escaping into gRPC.
template <typename Body>
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* ctx, Body body) {
  auto* r = ctx->DefaultReactor();
  Status st;
  try {
    st = body();
  } catch (const StoreError& e) {
    spdlog::warn("store: {}", e.what());
    st = StoreStatus(e);
  } catch (const std::exception& e) {
    spdlog::error("handler: {}", report::Escaped(e.what()));
    st = {StatusCode::INTERNAL, e.what()};
  }
  r->Finish(st);
  return r;
}

}  // namespace

grpc::ServerReadReactor<v1::UploadRecordingRequest>* NoiseAnalysisServiceImpl::UploadRecording(
    grpc::CallbackServerContext* ctx, v1::Job* response) {
  return new UploadReactor(*this, ctx, response);
}

grpc::ServerReadReactor<v1::StreamSamplesRequest>* NoiseAnalysisServiceImpl::StreamSamples(
    grpc::CallbackServerContext* ctx, v1::Job* response) {
  return new StreamReactor(*this, ctx, response);
}

grpc::ServerWriteReactor<v1::JobEvent>* NoiseAnalysisServiceImpl::WatchJob(
    grpc::CallbackServerContext* ctx, const v1::WatchJobRequest* request) {
  return new WatchReactor(*this, ctx, request->name());
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::WaitJob(grpc::CallbackServerContext* ctx,
                                                            const v1::WaitJobRequest* request,
                                                            v1::Job* response) {
  return new WaitReactor(*this, ctx, *request, response);
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetUpload(grpc::CallbackServerContext* ctx,
                                                              const v1::GetUploadRequest* request,
                                                              v1::Upload* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    std::string room;
    Status st = RoomFor(id, request->room(), &room);
    auto up = st.ok() ? store_.GetUpload(UploadKey(room, request->upload_id())) : std::nullopt;
    if (!id.submit) {
      return {StatusCode::PERMISSION_DENIED, "this token lacks the 'submit' role"};
    } else if (!st.ok()) {
      return st;
    } else if (!up) {
      return {StatusCode::NOT_FOUND, "uploads/" + request->upload_id() + " does not exist"};
    } else {
      response->set_upload_id(request->upload_id());
      response->set_room(up->room);
      if (up->job_id != 0) {
        response->set_job(JobName(up->job_id));
        if (auto job = store_.GetJob(up->job_id)) response->set_committed_bytes(job->size_bytes);
      } else {
        std::error_code ec;
        auto size = fs::file_size(up->spool_path, ec);
        response->set_committed_bytes(ec ? 0 : size);
      }
      return Status::OK;
    }
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetJob(grpc::CallbackServerContext* ctx,
                                                           const v1::GetJobRequest* request,
                                                           v1::Job* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job);
    if (st.ok()) *response = ToProto(job);
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::ListJobs(grpc::CallbackServerContext* ctx,
                                                             const v1::ListJobsRequest* request,
                                                             v1::ListJobsResponse* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (!id.read) {
      return {StatusCode::PERMISSION_DENIED, "this token lacks the 'read' role"};
    }
    JobFilter f;
    f.room = (id.authenticated && !id.admin) ? id.room : request->room();
    if (request->state() != v1::JOB_STATE_UNSPECIFIED) {
      if (!v1::JobState_IsValid(request->state())) {
        return {StatusCode::INVALID_ARGUMENT, "unknown state value"};
      }
      std::string name = v1::JobState_Name(request->state()).substr(10);  // after "JOB_STATE_"
      f.state = ParseJobState(name);
    }
    if (!request->label().empty()) {
      auto eq = request->label().find('=');
      if (eq == std::string::npos || eq == 0) {
        return {StatusCode::INVALID_ARGUMENT, "label filter must be key=value"};
      }
      f.label_key = request->label().substr(0, eq);
      f.label_value = request->label().substr(eq + 1);
    }
    int size = request->page_size() <= 0 ? 50 : std::min(request->page_size(), 1000);
    int64_t before = 0;
    if (!request->page_token().empty()) {
      char* end = nullptr;
      before = std::strtoll(request->page_token().c_str(), &end, 10);
      if (!end || *end != '\0' || before <= 0) {
        return {StatusCode::INVALID_ARGUMENT, "page_token is not one this server returned"};
      }
    }
    auto jobs = store_.ListJobs(f, before, size + 1);
    for (int i = 0; i < std::min<int>(size, jobs.size()); ++i)
      *response->add_jobs() = ToProto(jobs[i]);
    if (static_cast<int>(jobs.size()) > size) {
      response->set_next_page_token(std::to_string(jobs[size - 1].id));
    }
    return Status::OK;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::CancelJob(grpc::CallbackServerContext* ctx,
                                                              const v1::CancelJobRequest* request,
                                                              v1::Job* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job, /*need_submit=*/true);
    if (st.ok()) {
      auto updated = store_.RequestCancel(job.id);
      pool_.Cancel(job.id);
      events_.Publish(job.id);
      spdlog::info("job {} room={}: cancel requested", job.id, job.room);
      *response = ToProto(updated ? *updated : job);
    }
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetResult(grpc::CallbackServerContext* ctx,
                                                              const v1::GetResultRequest* request,
                                                              v1::AnalysisResult* response) {
  return Answer(ctx, [&]() -> Status {
    JobRecord job;
    Status st = Visible(*ctx, request->name(), &job);
    if (st.ok()) {
      if (job.state != JobState::kSucceeded) {
        std::string why = job.state == JobState::kFailed ? " (" + job.error_message + ")" : "";
        st = {StatusCode::FAILED_PRECONDITION, request->name() + " is " + JobStateName(job.state) +
                                                   why + "; a result exists once it SUCCEEDED"};
      } else if (auto json = store_.GetResult(job.id)) {
        *response = ResultToProto(job.id, *json);
      } else {
        st = {StatusCode::INTERNAL, "the result of " + request->name() + " is missing"};
      }
    }
    return st;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetServerStatus(
    grpc::CallbackServerContext* ctx, const v1::GetServerStatusRequest*,
    v1::ServerStatus* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (!id.read) {
      return {StatusCode::PERMISSION_DENIED, "this token lacks the 'read' role"};
    }
    response->set_version(options_.version);
    auto up = std::chrono::steady_clock::now() - started_;
    auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(up).count();
    response->mutable_uptime()->set_seconds(ms / 1000);
    response->mutable_uptime()->set_nanos(static_cast<int32_t>(ms % 1000) * 1000000);
    // A room's token sees its room's jobs only.
    auto counts = store_.CountByState(id.authenticated && !id.admin ? id.room : "");
    response->set_queue_depth(Count(counts, "QUEUED"));
    response->set_workers(pool_.size());
    response->set_workers_busy(pool_.busy());
    for (const auto& [k, v] : counts) (*response->mutable_jobs_by_state())[k] = v;
    return Status::OK;
  });
}

}  // namespace mocapnoise::server
