#include "upload_reactor.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <set>

#include "call_support.h"
#include "convert.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/report/escape.h"
#include "sequenced_reader.h"
#include "spool_file.h"

namespace mocapnoise::server {

namespace fs = std::filesystem;

namespace {

constexpr size_t kMaxChunkBytes = size_t{1} << 20;

class UploadReactor final : public SequencedReader<v1::UploadRecordingRequest> {
 public:
  UploadReactor(NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out)
      : SequencedReader(ctx, s.disk(), s.timer(), s.options().idle_timeout),
        s_(s),
        out_(out),
        id_(s.Caller(*ctx)),
        ticket_(s.admission()) {
    Start(s_.OpenSubmission(id_, ticket_));
  }

 private:
  Status HandleMessage(const v1::UploadRecordingRequest& m) override {
    if (trailer_done_) return Status::OK;  // the job exists; anything after it is ignored
    switch (m.part_case()) {
      case v1::UploadRecordingRequest::kHeader:
        return Header(m.header());
      case v1::UploadRecordingRequest::kChunk:
        return Chunk(m.chunk());
      case v1::UploadRecordingRequest::kTrailer:
        return Trailer(m.trailer());
      default:
        return {StatusCode::INVALID_ARGUMENT, "empty message: set header, chunk or trailer"};
    }
  }

  Status HandleEnd() override {
    if (trailer_done_) return Status::OK;  // the client's half-close after the trailer
    return {StatusCode::INVALID_ARGUMENT,
            got_header_ ? "the stream ended before the trailer; " + std::to_string(committed_) +
                              " bytes are kept: resume from there (GetUpload)"
                        : std::string("the stream ended before the header")};
  }

  // The committed bytes stay for resuming. Before the header there is no upload to resume.
  Status HandleIdle() override {
    file_.Close();
    const std::string idle = IdleMessage(s_.options().idle_timeout);
    if (!got_header_) return {StatusCode::DEADLINE_EXCEEDED, idle + " before sending its header"};
    return {StatusCode::DEADLINE_EXCEEDED, idle + "; " + std::to_string(committed_) +
                                               " bytes are kept: resume from there (GetUpload)"};
  }

  void OnFailed(const Status&) override {}  // each handler discarded what could not be kept

  void OnFinish(const Status& st) override {
    // The client may resume the moment it sees the status: release the upload id now, not
    // when gRPC gets round to OnDone.
    ticket_.Reset();
    if (!st.ok() && !upload_id_.empty()) {
      spdlog::info("upload {} room={}: {} ({})", upload_id_, room_.empty() ? id_.room : room_,
                   report::Escaped(st.error_message()), static_cast<int>(st.error_code()));
    }
  }

  // Forgets the upload entirely (its bytes cannot become a job).
  void Discard() {
    file_.Close();
    std::error_code ec;
    fs::remove(spool_, ec);
    s_.store().DeleteUpload(key_);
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
    spool_ = (fs::path(s_.options().data_dir) / "uploads" /
              (api::Sha256Hex(key_).substr(0, 32) + ".part"))
                 .string();
    sha_ = std::make_unique<api::Sha256>();
    if (auto up = s_.store().GetUpload(key_)) {
      v1::UploadHeader old;
      old.ParseFromString(up->header);
      if (old.request_id() != h.request_id()) {
        return {StatusCode::ALREADY_EXISTS, "upload_id " + upload_id_ +
                                                " belongs to another upload (request_id " +
                                                old.request_id() + "); use a new upload_id"};
      }
      if (RequestHash("upload", old.file_name(), old.format(), old.spec(), Labels(old.labels()),
                      old.capture_time(), "") != hash_) {
        return {StatusCode::ALREADY_EXISTS,
                "request_id " + h.request_id() +
                    " was used for a different request (another file name, options or "
                    "labels); use a new request_id"};
      }
      if (up->job_id != 0) {
        auto job = s_.store().GetJob(up->job_id);
        if (!job) {
          FinishAfterThis();  // the job is gone (deleted): nothing to compare or return
          return Status::OK;
        }
        // A retry of a finished upload gets its job, but only for the same bytes: the trailer's
        // SHA-256 decides (Trailer), as for a new upload. A declared size that differs decides
        // at once.
        if (h.expected_size_bytes() != 0 && h.expected_size_bytes() != job->size_bytes) {
          return ReusedFor(*job);
        }
        replay_of_ = std::move(job);
        return Status::OK;
      }
      // Resume: keep the committed bytes and hash them again, if the rest fits on the disk.
      if (h.expected_size_bytes() != 0) {
        std::error_code ec;
        const uint64_t have = fs::file_size(spool_, ec);
        const uint64_t kept = ec ? 0 : have;
        if (Status st = s_.admission().CheckFits(
                h.expected_size_bytes() > kept ? h.expected_size_bytes() - kept : 0);
            !st.ok()) {
          return {st.error_code(), st.error_message() + "; the " + std::to_string(kept) +
                                       " bytes received are kept"};
        }
      }
      if (Status st = OpenSpool(
              [&] {
                file_ = SpoolFile::Resume(spool_,
                                          [this](const char* p, size_t n) { sha_->Update(p, n); });
              },
              "upload");
          !st.ok()) {
        return st;
      }
      committed_ = file_.size_bytes();
      spdlog::info("upload {} room={}: resuming at byte {}", upload_id_, room_, committed_);
      return Status::OK;
    }
    // A declared size that cannot fit is refused now, not after spooling most of it.
    if (h.expected_size_bytes() != 0) {
      if (Status st = s_.admission().CheckFits(h.expected_size_bytes()); !st.ok()) return st;
    }
    UploadRecord rec;
    rec.upload_id = key_;
    rec.room = room_;
    rec.header = h.SerializeAsString();
    rec.spool_path = spool_;
    s_.store().PutUpload(rec);
    if (Status st = OpenSpool([&] { file_ = SpoolFile::Create(spool_); }, "upload"); !st.ok()) {
      return st;
    }
    return Status::OK;
  }

  Status Chunk(const v1::UploadChunk& c) {
    if (!got_header_) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    if (c.data().size() > kMaxChunkBytes) {
      return {StatusCode::INVALID_ARGUMENT, "chunks carry at most 1 MiB; this one has " +
                                                std::to_string(c.data().size()) + " bytes"};
    }
    if (replay_of_) return Status::OK;  // the bytes are stored; the trailer's hash decides
    if (c.offset_bytes() > committed_) {
      return {StatusCode::ABORTED, "chunk at byte " + std::to_string(c.offset_bytes()) +
                                       " but only " + std::to_string(committed_) +
                                       " bytes are committed: send from byte " +
                                       std::to_string(committed_)};
    }
    uint64_t skip = committed_ - c.offset_bytes();  // already have these (a resend)
    resent_bytes_ += std::min<uint64_t>(skip, c.data().size());
    if (skip >= c.data().size()) {
      NoProgress();
      return Status::OK;
    }
    const char* p = c.data().data() + skip;
    size_t n = c.data().size() - skip;
    if (committed_ + n > s_.options().max_upload_bytes) {
      Discard();
      return {StatusCode::RESOURCE_EXHAUSTED, "the upload exceeds the server's limit of " +
                                                  std::to_string(s_.options().max_upload_bytes) +
                                                  " bytes (--max-upload-mb)"};
    }
    // Refused for disk space, an upload keeps what it committed (the reserve stays free for
    // the store: the check comes before each chunk), resumable like a broken connection.
    if (Status st = s_.admission().CheckDisk(); !st.ok()) return KeptForDisk(st.error_message());
    if (int err = file_.Append(p, n); err != 0) {
      if (err == ENOSPC || err == EDQUOT) {
        if (file_.Truncate(committed_) == 0) {  // drops the part of the chunk that was written
          return KeptForDisk("the server's disk is full");
        }
      }
      Discard();
      return {
          err == ENOSPC || err == EDQUOT ? StatusCode::RESOURCE_EXHAUSTED : StatusCode::UNAVAILABLE,
          std::string("the server cannot write to its data directory (") + std::strerror(err) +
              "); the upload was discarded, send it again later"};
    }
    sha_->Update(p, n);
    committed_ += n;
    if (s_.options().metrics) s_.options().metrics->UploadBytes(n);
    return Status::OK;
  }

  Status KeptForDisk(const std::string& why) {
    file_.Close();
    return {StatusCode::RESOURCE_EXHAUSTED,
            why + "; the " + std::to_string(committed_) +
                " bytes received are kept: resume from there (GetUpload) once space is freed"};
  }

  Status ReusedFor(const JobRecord& job) const {
    return {StatusCode::ALREADY_EXISTS,
            "request_id " + header_.request_id() + " was used for a different request (" +
                JobName(job.id) + ": another file or other options); use a new request_id"};
  }

  Status Trailer(const v1::UploadTrailer& t) {
    if (!got_header_) return {StatusCode::INVALID_ARGUMENT, "the first message must be the header"};
    if (replay_of_) {
      if (t.total_size_bytes() != replay_of_->size_bytes ||
          RequestHash("upload", header_.file_name(), header_.format(), header_.spec(),
                      Labels(header_.labels()), header_.capture_time(),
                      t.sha256_hex()) != replay_of_->request_hash) {
        return ReusedFor(*replay_of_);
      }
      *out_ = s_.ToProto(*replay_of_);
      trailer_done_ = true;
      return Status::OK;
    }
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
    fs::path final_path = fs::path(s_.options().data_dir) / "recordings" /
                          (fs::path(spool_).stem().string() + SafeExtension(header_.file_name()));
    if (int err = file_.Commit(final_path.string()); err != 0) {
      Discard();
      return {StatusCode::UNAVAILABLE, "the server could not store the upload (" +
                                           std::string(std::strerror(err)) +
                                           "); it was discarded, send it again"};
    }

    JobMeta meta;
    meta.file_name = header_.file_name();
    meta.format = header_.format();
    meta.spec = header_.spec();
    meta.capture_time = header_.capture_time();
    meta.recording_sha256 = actual;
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
    if (resent_bytes_ > 0) {  // harmless, but a client that resumes properly sends none
      spdlog::info("upload {}: {} bytes were sent again that the server already had", upload_id_,
                   resent_bytes_);
    }
    s_.pool().Wake();
    s_.events().Publish(outcome.job.id);
    *out_ = s_.ToProto(outcome.job);
    // Finish after the client's half-close ("read until ok=false", HandleEnd), so the call
    // completes on both sides and shutdown does not wait for it.
    trailer_done_ = true;
    return Status::OK;
  }

  NoiseAnalysisServiceImpl& s_;
  v1::Job* out_;
  Identity id_;
  AdmissionTicket ticket_;
  // Only the disk task touches these (one at a time); the idle check and OnFinish read them
  // while no task runs.
  v1::UploadHeader header_;
  bool got_header_ = false, trailer_done_ = false;
  std::optional<JobRecord> replay_of_;  // the job of a finished upload sent again
  std::string upload_id_, key_, room_, hash_, spool_;
  SpoolFile file_;
  std::unique_ptr<api::Sha256> sha_;
  uint64_t committed_ = 0;
  uint64_t resent_bytes_ = 0;  // bytes of chunks below committed_ (a client that started over)
};

}  // namespace

grpc::ServerReadReactor<v1::UploadRecordingRequest>* NewUploadReactor(
    NoiseAnalysisServiceImpl& s, grpc::CallbackServerContext* ctx, v1::Job* out) {
  return new UploadReactor(s, ctx, out);
}

}  // namespace mocapnoise::server
