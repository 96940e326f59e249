#include "upload.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "job_wait.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/recording_format.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "remote_commands.h"
#include "request_args.h"

namespace mocapnoise::cli {

namespace {

constexpr size_t kChunkBytes = size_t{1} << 20;  // the server's limit per chunk
constexpr int kAttempts = 5;

// What is sent before the file's bytes.
struct UploadPlan {
  pb::UploadHeader header;
  uint64_t size_bytes = 0;
  std::string sha_before;  // of the file before the upload, when the request id needed it
};

pb::RecordingFormat FormatFlagToProto(const std::string& f) {
  std::optional<Format> format = ParseFormat(f);
  if (!format) {
    throw SpecError("--format must be auto, c3d, csv, trc or series (got '" + f + "')");
  }
  return api::FormatToProto(*format);
}

// The same file with the same request is the same job, so a hook that runs twice (or a client
// restarted mid-upload) never analyses a recording twice.
std::string DefaultRequestId(const std::string& file_sha, const std::string& room,
                             const pb::UploadHeader& header,
                             const std::map<std::string, std::string>& labels) {
  std::string canon = file_sha + "\n" + room + "\n" + header.file_name() + "\n" +
                      std::to_string(header.format()) + "\n" + header.spec().SerializeAsString();
  for (const auto& [k, v] : labels) canon += "\n" + k + "=" + v;
  return api::Sha256Hex(canon).substr(0, 32);
}

UploadPlan PlanUpload(const SubmitArgs& a, const std::map<std::string, std::string>& extra_labels) {
  UploadPlan p;
  pb::UploadHeader& header = p.header;
  header.set_file_name(FileName(a.in.path));
  header.set_format(FormatFlagToProto(a.in.format));
  *header.mutable_spec() = api::SpecToProto(a.spec, a.in.Options().rate_hz);
  header.set_room(a.room);
  auto labels = ParseLabels(a.labels);
  for (const auto& [k, v] : extra_labels) labels.emplace(k, v);
  for (const auto& [k, v] : labels) (*header.mutable_labels())[k] = v;
  // The default request id needs the file's hash before the header; with a given request id
  // the file is hashed as it is sent (one read of the file instead of two).
  std::string request_id = a.request_id;
  if (request_id.empty()) {
    p.sha_before = api::FileSha256Hex(a.in.path, &p.size_bytes);
    request_id = DefaultRequestId(p.sha_before, a.room, header, labels);
  } else {
    std::error_code ec;
    p.size_bytes = std::filesystem::file_size(a.in.path, ec);
    if (ec) throw SpecError("cannot read " + a.in.path + ": " + ec.message());
  }
  header.set_request_id(request_id);
  // Documented (README): upload_id = first 32 hex digits of sha256("upload:" + request_id).
  header.set_upload_id(api::Sha256Hex("upload:" + request_id).substr(0, 32));
  header.set_expected_size_bytes(p.size_bytes);
  return p;
}

// Bytes of this upload the server already holds (0 for a new one); nullopt when the server
// was unavailable and the attempt should be repeated (after a pause).
std::optional<uint64_t> CommittedBytes(Client& c, const UploadPlan& p, const std::string& room,
                                       int attempt) {
  pb::GetUploadRequest req;
  req.set_upload_id(p.header.upload_id());
  req.set_room(room);  // upload ids are scoped by room: probe the room uploaded into
  pb::Upload up;
  auto ctx = c.Context(c.options().rpc_timeout_s);
  grpc::Status st = c.stub().GetUpload(ctx.get(), req, &up);
  if (st.ok()) return up.committed_bytes();
  if (st.error_code() == grpc::NOT_FOUND) return 0;
  if (st.error_code() == grpc::UNAVAILABLE && attempt < kAttempts) {
    std::this_thread::sleep_for(std::chrono::seconds(attempt));
    return std::nullopt;
  }
  c.Fail(st);
}

// Reads a file front to back in chunks into one reused buffer, hashing what it reads.
class ChunkReader {
 public:
  explicit ChunkReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw SpecError("cannot read " + path);
  }

  // The next min(kChunkBytes, end - at) bytes into data.
  void Read(std::string& data, uint64_t at, uint64_t end) {
    data.resize(static_cast<size_t>(std::min<uint64_t>(kChunkBytes, end - at)));
    in_.read(data.data(), static_cast<std::streamsize>(data.size()));
    if (static_cast<size_t>(in_.gcount()) != data.size()) {
      throw Error(path_ + " shrank while it was uploaded");
    }
    hash_.Update(data.data(), data.size());
  }

  std::string HexDigest() { return hash_.HexDigest(); }

 private:
  std::string path_;
  std::ifstream in_;
  api::Sha256 hash_;
};

// A progress bar on stderr, redrawn at most every 200 ms and at the end.
class ProgressBar {
 public:
  explicit ProgressBar(bool show) : show_(show) {}

  void Update(uint64_t sent, uint64_t size) {
    auto now = std::chrono::steady_clock::now();
    if (!show_ || (now - last_draw_ <= std::chrono::milliseconds(200) && sent != size)) return;
    last_draw_ = now;
    int width = 30, filled = static_cast<int>(width * static_cast<double>(sent) / size);
    std::fprintf(stderr, "\rupload [%s%s] %5.1f%% of %.1f MB", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), 100.0 * sent / size, size / 1e6);
  }

 private:
  bool show_;
  std::chrono::steady_clock::time_point last_draw_ = std::chrono::steady_clock::now();
};

// One UploadRecording call: the header, the bytes from offset on, the trailer.
grpc::Status SendFile(Client& c, const UploadPlan& p, const std::string& path, uint64_t offset,
                      bool show, pb::Job* job) {
  auto ctx = c.Context(0);
  auto writer = c.stub().UploadRecording(ctx.get(), job);
  pb::UploadRecordingRequest msg;
  *msg.mutable_header() = p.header;
  bool ok = writer->Write(msg);
  ChunkReader reader(path);
  // One message whose data string is read into in place: no fresh 1 MiB block per chunk.
  pb::UploadRecordingRequest chunk;
  std::string& data = *chunk.mutable_chunk()->mutable_data();
  for (uint64_t at = 0; at < offset; at += data.size()) reader.Read(data, at, offset);  // resumed
  const uint64_t size = p.size_bytes;
  uint64_t sent = offset;
  ProgressBar bar(show);
  while (ok && sent < size) {
    reader.Read(data, sent, size);
    chunk.mutable_chunk()->set_offset_bytes(sent);
    ok = writer->Write(chunk);
    sent += data.size();
    bar.Update(sent, size);
  }
  if (ok) {
    std::string sha = reader.HexDigest();
    if (!p.sha_before.empty() && sha != p.sha_before) {
      throw Error(path + " changed while it was uploaded");
    }
    pb::UploadRecordingRequest trailer;
    trailer.mutable_trailer()->set_total_size_bytes(size);
    trailer.mutable_trailer()->set_sha256_hex(sha);
    writer->Write(trailer);
  }
  writer->WritesDone();
  return writer->Finish();
}

// The checks analyze makes before reading (core/io/read_recording.cc), made before
// connecting, so a wrong path is exit 2 with the OS's reason whether or not the server is up.
void CheckRecordingPath(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw SpecError(path + ": expected a readable file, found open (" + std::strerror(errno) + ")");
  }
  struct stat st {};
  const bool dir = ::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode);
  ::close(fd);
  if (dir) throw SpecError(path + ": expected a recording file, found a directory");
}

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a) {
  a.out.Check();
  a.in.Options();  // usage errors (--rate with --tau0, a bad format) before connecting
  CheckRecordingPath(a.in.path);
  Client c(o);
  pb::Job job = Upload(c, a, {});
  return FinishWithJob(c, job, a.wait, a.out, a.wait_timeout_s);
}

}  // namespace

pb::Job Upload(Client& c, const SubmitArgs& a,
               const std::map<std::string, std::string>& extra_labels) {
  const UploadPlan plan = PlanUpload(a, extra_labels);
  const bool show = !a.out.json && isatty(2);
  pb::Job job;
  for (int attempt = 1;; ++attempt) {
    std::optional<uint64_t> offset = CommittedBytes(c, plan, a.room, attempt);
    if (!offset) continue;
    grpc::Status st = SendFile(c, plan, a.in.path, *offset, show, &job);
    if (show) std::fprintf(stderr, "\n");
    if (st.ok()) break;
    bool retry = (st.error_code() == grpc::UNAVAILABLE || st.error_code() == grpc::ABORTED) &&
                 attempt < kAttempts;
    if (!retry) c.Fail(InTermsOfRequestIdFlag(st, a.request_id));
    std::cerr << "mocapnoise: upload interrupted (" << StatusCodeName(st.error_code()) << ": "
              << st.error_message() << "); resuming\n";
    std::this_thread::sleep_for(std::chrono::seconds(attempt));
  }
  return job;
}

void AddSubmitCommand(CLI::App& app, CommandTable& commands) {
  auto remote = std::make_shared<RemoteOptions>();
  auto a = std::make_shared<SubmitArgs>();
  CLI::App* submit =
      app.add_subcommand("submit", "Upload a recording to a mocapnoised and queue its analysis");
  submit->add_option("FILE", a->in.path, "Recording (C3D, CSV, TRC, series)")->required();
  AddAnalysisOptions(submit, a->in, a->spec);
  submit->add_option("--room", a->room, "Room (default: the token's room)");
  submit->add_option("--label", a->labels, "KEY=VALUE label; repeatable");
  submit->add_option("--request-id", a->request_id,
                     "Idempotency key (default: derived from the file and the request, so the "
                     "same submission twice is one job)");
  submit->add_flag("--wait", a->wait,
                   "Wait for the analysis and print its result (implied by --csv and --plot)");
  submit->add_option("--wait-timeout", a->wait_timeout_s, "Give up waiting after S s");
  AddOutputOptions(submit, a->out,
                   "JSON: the job, or with --wait the result in the analyze --json schema");
  AddRemoteOptions(submit, *remote);
  commands.Add(submit, [remote, a] { return RunSubmit(*remote, *a); });
}

}  // namespace mocapnoise::cli
