// `mocapnoise stream`: a recording's frames, or CSV frames arriving on stdin, sent as one
// StreamSamples call.

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <type_traits>

#include "client.h"
#include "job_wait.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "remote_commands.h"
#include "request_args.h"

namespace mocapnoise::cli {

namespace {

using StreamWriter = grpc::ClientWriter<pb::StreamSamplesRequest>;

struct StreamArgs {
  CommonInput in;  // a recording, or "-" for CSV frames on stdin; --format, --rate, --tau0
  std::vector<std::string> markers;  // for stdin: names, in column order (x,y,z each)
  std::string room, name, request_id;
  std::vector<std::string> labels;
  bool realtime = false, wait = false;
  int batch_frames = 1000;
  report::SpecArgs spec;
  OutputArgs out;
};

// What is streamed: the marker names and rate (from the file, or the command line for stdin)
// and the file's quantisation step (none for stdin: each channel's own smallest step).
struct StreamSource {
  bool from_stdin = false;
  std::vector<std::string> markers;
  double rate_hz = 0;
  double resolution_mm = 0;
  bool resolution_stated = false;
};

StreamSource StdinSource(const StreamArgs& a) {
  StreamSource s;
  s.from_stdin = true;
  const ReadOptions ro = a.in.Options();  // --rate or --tau0
  // Live: frames are sent as they arrive on stdin, not after it ends.
  if (a.markers.empty()) throw SpecError("stream -: give --markers A,B,...");
  if (!ro.rate_hz) throw SpecError("stream -: give --rate HZ (or --tau0 S)");
  s.markers = a.markers;
  s.rate_hz = *ro.rate_hz;
  return s;
}

std::string RandomRequestId() {
  unsigned char r[16];
  std::ifstream("/dev/urandom", std::ios::binary).read(reinterpret_cast<char*>(r), 16);
  return api::HexEncode(std::string_view(reinterpret_cast<const char*>(r), 16));
}

pb::StreamHeader BuildHeader(const StreamArgs& a, const StreamSource& s) {
  pb::StreamHeader h;
  h.set_name(a.name.empty() ? (s.from_stdin ? "stdin" : FileName(a.in.path)) : a.name);
  h.set_room(a.room);
  h.set_rate_hz(s.rate_hz);
  h.set_resolution_mm(s.resolution_mm);
  h.set_resolution_stated(s.resolution_stated);
  // Rows of text: the server takes the step from all of them, as a CSV of the rows gives it.
  h.set_resolution_from_values(s.from_stdin);
  for (const auto& m : s.markers) h.add_markers(m);
  *h.mutable_spec() = api::SpecToProto(a.spec, std::nullopt);
  for (const auto& [k, v] : ParseLabels(a.labels)) (*h.mutable_labels())[k] = v;
  h.set_request_id(a.request_id.empty() ? RandomRequestId() : a.request_id);
  return h;
}

// The server takes messages of at most 4 MiB: with many markers a batch is cut to fit (the
// frames and their order are the same; only the number of messages changes).
size_t BatchFrames(int requested, size_t markers) {
  return std::min<size_t>(static_cast<size_t>(requested),
                          std::max<size_t>(1, ((size_t{4} << 20) - 4096) / (24 * markers)));
}

// One stdin line's x,y,z values: comma-separated (empty field = occluded) or
// whitespace-separated; "nan" = occluded. Throws SpecError naming the line.
std::vector<double> ParseFrameLine(const std::string& line, uint64_t line_no, size_t markers) {
  std::vector<std::string> fields;
  if (line.find(',') != std::string::npos) {
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');) fields.push_back(f);
    if (line.back() == ',') fields.emplace_back();
  } else {
    std::istringstream ss(line);
    for (std::string f; ss >> f;) fields.push_back(f);
  }
  std::vector<double> values;
  for (std::string field : fields) {
    field.erase(0, field.find_first_not_of(" \t\r"));
    field.erase(field.find_last_not_of(" \t\r") + 1);
    if (field.empty() || field == "nan" || field == "NaN") {
      values.push_back(std::nan(""));
      continue;
    }
    char* stop = nullptr;
    double v = std::strtod(field.c_str(), &stop);
    if (!stop || *stop != '\0' || !std::isfinite(v)) {
      throw SpecError("stdin:" + std::to_string(line_no) + ": expected a number, found '" + field +
                      "'");
    }
    values.push_back(v);
  }
  if (values.size() != 3 * markers) {
    throw SpecError("stdin:" + std::to_string(line_no) + ": expected " +
                    std::to_string(3 * markers) + " values (x,y,z of " + std::to_string(markers) +
                    " marker(s)), found " + std::to_string(values.size()));
  }
  return values;
}

// Lines of stdin, read with read(2) so that waiting for one can time out: std::getline cannot,
// and its buffer would hide from poll(2) the lines it already holds.
class StdinLines {
 public:
  enum class Got { kLine, kTimeout, kEnd };

  // The next line, without its '\n'; kTimeout when none was completed within timeout_ms.
  Got Next(std::string* line, int timeout_ms) {
    for (;;) {
      const size_t nl = buf_.find('\n', pos_);
      if (nl != std::string::npos) {
        line->assign(buf_, pos_, nl - pos_);
        pos_ = nl + 1;
        return Got::kLine;
      }
      if (eof_) {
        if (pos_ == buf_.size()) return Got::kEnd;
        line->assign(buf_, pos_, std::string::npos);  // a last line without '\n'
        pos_ = buf_.size();
        return Got::kLine;
      }
      buf_.erase(0, pos_);
      pos_ = 0;
      pollfd p{STDIN_FILENO, POLLIN, 0};
      const int ready = ::poll(&p, 1, timeout_ms);
      if (ready == 0) return Got::kTimeout;
      if (ready < 0 && errno != EINTR) throw Error(std::string("stdin: ") + std::strerror(errno));
      if (ready < 0) continue;
      char chunk[1 << 16];
      const ssize_t n = ::read(STDIN_FILENO, chunk, sizeof chunk);
      if (n < 0 && errno != EINTR && errno != EAGAIN) {
        throw Error(std::string("stdin: ") + std::strerror(errno));
      }
      if (n == 0) eof_ = true;
      if (n > 0) buf_.append(chunk, static_cast<size_t>(n));
    }
  }

  // A whole line is already read: the source is ahead, so a batch may wait to fill.
  bool LineWaiting() const { return buf_.find('\n', pos_) != std::string::npos; }

 private:
  std::string buf_;
  size_t pos_ = 0;
  bool eof_ = false;
};

// How long stdin may be quiet before an empty batch asks whether the call is still alive. The
// server does not count it as activity, so its idle timeout still ends a quiet stream, and this
// command then learns it at once instead of when the next line comes (or never).
constexpr int kStdinProbeIntervalMs = 1000;

// Sends stdin's frames until it ends or the call breaks; false when a write failed. A bad line
// cancels the call (the server keeps nothing of it) and throws.
bool SendStdinFrames(StreamWriter& writer, grpc::ClientContext& ctx, size_t markers,
                     size_t batch_frames) {
  const size_t per_frame = 3 * markers;
  bool ok = true;
  uint64_t sent = 0, line_no = 0;
  pb::StreamSamplesRequest batch;
  auto flush = [&] {
    if (batch.frames().positions_mm_size() == 0) return;
    batch.mutable_frames()->set_first_frame(sent);
    sent += batch.frames().positions_mm_size() / per_frame;
    ok = writer.Write(batch);
    batch.Clear();
  };
  StdinLines in;
  std::string line;
  while (ok) {
    const StdinLines::Got got = in.Next(&line, kStdinProbeIntervalMs);
    if (got == StdinLines::Got::kEnd) break;
    if (got == StdinLines::Got::kTimeout) {
      pb::StreamSamplesRequest probe;
      probe.mutable_frames()->set_first_frame(sent);
      ok = writer.Write(probe);
      continue;
    }
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::vector<double> values;
    try {
      values = ParseFrameLine(line, line_no, markers);
    } catch (const SpecError&) {
      ctx.TryCancel();
      throw;
    }
    for (double v : values) batch.mutable_frames()->add_positions_mm(v);
    // Send when the batch is full or nothing more is waiting (a live source).
    if (static_cast<size_t>(batch.frames().positions_mm_size()) >= batch_frames * per_frame ||
        !in.LineWaiting()) {
      flush();
    }
  }
  if (ok) flush();
  return ok;
}

// Writes frames [i0, i1) of the run's tracks (track indices) frame-major as T, occluded
// samples as NaN; returns whether every value survived the conversion bit for bit (the
// canonical NaN does). Marker by marker, so the inner loop walks three arrays and a flag
// array; the check XORs bits (no comparison's NaN rules, no branch).
template <typename T>
[[gnu::noinline]] bool FillValues(const FrameRun& run, uint64_t i0, uint64_t i1, T* out) {
  const size_t per_frame = 3 * run.markers.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  uint64_t changed_bits = 0;
  for (size_t j = 0; j < run.markers.size(); ++j) {
    const MarkerTrack& m = *run.markers[j];
    const double* axes[3] = {m.x.data(), m.y.data(), m.z.data()};
    const uint8_t* flags = m.flags.data();
    T* o = out + 3 * j;
    for (uint64_t i = i0; i < i1; ++i, o += per_frame) {
      const bool valid = (flags[i] & kSampleValid) != 0;
      for (int k = 0; k < 3; ++k) {
        const double v = valid ? axes[k][i] : nan;
        o[k] = static_cast<T>(v);
        changed_bits |=
            std::bit_cast<uint64_t>(static_cast<double>(o[k])) ^ std::bit_cast<uint64_t>(v);
      }
    }
  }
  return changed_bits == 0;
}

// Fills `fb` with frames [f0, f1) of `markers` (occluded samples as NaN): in positions_mm_f32
// when every value of the batch is exactly a float32 (C3D float markers are), which halves the
// bytes sent, else in positions_mm. The server widens float32 values back exactly.
void FillBatch(const FrameRun& run, uint64_t f0, uint64_t f1, pb::FrameBatch* fb) {
  const int count = static_cast<int>((f1 - f0) * 3 * run.markers.size());
  fb->set_first_frame(f0);
  const uint64_t i0 = f0 - run.stored_first, i1 = f1 - run.stored_first;  // track indices
  // One pass as float32 (C3D float markers all are); doubles only when a value is not. A
  // refilled message keeps its buffer (its size is set once, not once a batch).
  fb->clear_positions_mm();
  auto* f32 = fb->mutable_positions_mm_f32();
  f32->Resize(count, 0);
  if (FillValues(run, i0, i1, f32->mutable_data())) return;
  fb->clear_positions_mm_f32();
  auto* f64 = fb->mutable_positions_mm();
  f64->Resize(count, 0);
  FillValues(run, i0, i1, f64->mutable_data());
}

// Batches handed from the reading thread (which fills them as frames are decoded) to the
// thread that writes them, in order: messages refilled in place, so each allocates its buffer
// once, and reading runs at most `slots` batches ahead of the network.
class BatchPipe {
 public:
  explicit BatchPipe(size_t slots) : slots_(slots) {
    for (auto& m : slots_) spare_.push_back(&m);
  }
  // A message to fill; nullptr once the writer has stopped (a write failed).
  pb::StreamSamplesRequest* Spare() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return stopped_ || !spare_.empty(); });
    if (stopped_) return nullptr;
    pb::StreamSamplesRequest* m = spare_.front();
    spare_.pop_front();
    return m;
  }
  void Ready(pb::StreamSamplesRequest* m) { Push(ready_, m); }
  void Close() {
    std::lock_guard lock(mu_);
    closed_ = true;
    cv_.notify_all();
  }
  // The next filled message; nullptr after Close when none is left.
  pb::StreamSamplesRequest* Next() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return closed_ || !ready_.empty(); });
    if (ready_.empty()) return nullptr;
    pb::StreamSamplesRequest* m = ready_.front();
    ready_.pop_front();
    return m;
  }
  void Done(pb::StreamSamplesRequest* m) { Push(spare_, m); }
  void Stop() {
    std::lock_guard lock(mu_);
    stopped_ = true;
    cv_.notify_all();
  }

 private:
  void Push(std::deque<pb::StreamSamplesRequest*>& q, pb::StreamSamplesRequest* m) {
    std::lock_guard lock(mu_);
    q.push_back(m);
    cv_.notify_all();
  }
  std::vector<pb::StreamSamplesRequest> slots_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<pb::StreamSamplesRequest*> spare_, ready_;  // under mu_
  bool closed_ = false, stopped_ = false;                // under mu_
};

// A write failed: the reading ends early (the call's status says why).
struct StreamBroke {};

// Whether the call's status ended the stream's job, so the command exits 3 like any cancelled
// or failed job, not 4 (unreachable) or 1. The call has no deadline of its own, so
// DEADLINE_EXCEEDED is the server's idle timeout (the job cancelled), CANCELLED is CancelJob's,
// ABORTED a server that stopped or another replica that ended the job (the job FAILED).
bool StreamJobEnded(const grpc::Status& st) {
  return st.error_code() == grpc::DEADLINE_EXCEEDED || st.error_code() == grpc::CANCELLED ||
         st.error_code() == grpc::ABORTED;
}

// Streams a recording file: the header and the first frames go out as soon as the reader has
// decoded them (ReadOptions::on_frames), the rest while it reads on, paced at the recording's
// rate when realtime. A file the reader refuses is refused before the server is contacted.
int StreamFile(const RemoteOptions& o, const StreamArgs& a) {
  ReadOptions ro = a.in.Options();
  ro.residuals = false;    // a stream carries positions only
  ro.keep_frames = false;  // each run is sent, then dropped
  std::unique_ptr<Client> c;
  std::unique_ptr<grpc::ClientContext> ctx;
  std::unique_ptr<StreamWriter> writer;
  pb::Job job;
  std::unique_ptr<BatchPipe> pipe;
  std::thread sender;
  size_t batch_frames = 0;
  uint64_t filled = 0;  // frames handed to the pipe
  auto start_call = [&](const FrameRun& run) {
    StreamSource source;
    for (const MarkerTrack* m : run.markers) source.markers.push_back(m->label);
    source.rate_hz = run.rate_hz;
    source.resolution_mm = run.resolution;
    source.resolution_stated = run.resolution_stated;
    c = std::make_unique<Client>(o);
    ctx = c->Context(0);
    writer = c->stub().StreamSamples(ctx.get(), &job);
    pb::StreamSamplesRequest msg;
    *msg.mutable_header() = BuildHeader(a, source);
    batch_frames = BatchFrames(a.batch_frames, source.markers.size());
    // The C3D reader hands over ~1 MB of the file's frames at a time: room for several such
    // runs, so it decodes on while they are sent, within 8 MiB of messages (each message's
    // memory is touched, and zero-filled by the kernel, once).
    const size_t batch_bytes = batch_frames * 24 * source.markers.size();
    pipe = std::make_unique<BatchPipe>(std::clamp<size_t>((size_t{8} << 20) / batch_bytes, 4, 512));
    if (!writer->Write(msg)) pipe->Stop();
    const double rate_hz = run.rate_hz;
    sender = std::thread([&pipe = *pipe, &writer, rate_hz, realtime = a.realtime] {
      const auto t0 = std::chrono::steady_clock::now();
      while (pb::StreamSamplesRequest* m = pipe.Next()) {
        if (realtime) {
          const double at_s = static_cast<double>(m->frames().first_frame()) / rate_hz;
          std::this_thread::sleep_until(
              t0 + std::chrono::microseconds(static_cast<int64_t>(1e6 * at_s)));
        }
        const bool ok = writer->Write(*m);
        pipe.Done(m);
        if (!ok) {
          pipe.Stop();
          return;
        }
      }
    });
  };
  ro.on_frames = [&](const FrameRun& run) {
    if (!writer) start_call(run);
    // Every frame of the run goes now (the reader drops them after this call): the run's
    // last batch may be short.
    const uint64_t upto = run.first + run.count;
    while (filled < upto) {
      pb::StreamSamplesRequest* m = pipe->Spare();
      if (m == nullptr) throw StreamBroke{};
      const uint64_t end = std::min<uint64_t>(upto, filled + batch_frames);
      FillBatch(run, filled, end, m->mutable_frames());
      pipe->Ready(m);
      filled = end;
    }
  };
  auto end_sender = [&] {
    if (pipe) pipe->Close();
    if (sender.joinable()) sender.join();
  };
  Recording rec;
  try {
    rec = ReadRecording(a.in.path, ro);
  } catch (const StreamBroke&) {
    // The server ended the call: its status (below) says why.
  } catch (...) {
    if (ctx) ctx->TryCancel();  // the server keeps nothing of a stream that did not close
    if (pipe) pipe->Stop();
    end_sender();
    throw;
  }
  end_sender();
  if (!writer) {
    throw SpecError(a.in.path + (rec.markers.empty()
                                     ? ": no markers to stream (streaming takes marker positions "
                                       "only; submit takes 6DOF files)"
                                     : ": no frames"));
  }
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  if (StreamJobEnded(st)) c->Fail(st, kExitJobFailed);
  c->Check(InTermsOfRequestIdFlag(st, a.request_id));
  return FinishWithJob(*c, job, a.wait, a.out, 0);
}

int RunStream(const RemoteOptions& o, const StreamArgs& a) {
  a.out.Check();
  if (a.in.path != "-") return StreamFile(o, a);
  const StreamSource source = StdinSource(a);
  Client c(o);
  pb::StreamSamplesRequest msg;
  *msg.mutable_header() = BuildHeader(a, source);
  pb::Job job;
  auto ctx = c.Context(0);
  auto writer = c.stub().StreamSamples(ctx.get(), &job);
  if (writer->Write(msg)) {
    SendStdinFrames(*writer, *ctx, source.markers.size(),
                    BatchFrames(a.batch_frames, source.markers.size()));
  }
  writer->WritesDone();
  const grpc::Status st = writer->Finish();
  if (StreamJobEnded(st)) c.Fail(st, kExitJobFailed);
  c.Check(InTermsOfRequestIdFlag(st, a.request_id));
  return FinishWithJob(c, job, a.wait, a.out, 0);
}

}  // namespace

void AddStreamCommand(CLI::App& app, CommandTable& commands) {
  auto remote = std::make_shared<RemoteOptions>();
  auto a = std::make_shared<StreamArgs>();
  CLI::App* stream = app.add_subcommand(
      "stream", "Send a recording's frames (or CSV frames on stdin) as live samples");
  stream->add_option("FILE", a->in.path, "Recording, or - for x,y,z,... rows on stdin")->required();
  AddAnalysisOptions(stream, a->in, a->spec);
  stream->add_option("--markers", a->markers, "Marker names of stdin columns")->delimiter(',');
  stream->add_option("--room", a->room, "Room (default: the token's room)");
  stream->add_option("--name", a->name, "Name shown for the job");
  stream->add_option("--label", a->labels, "KEY=VALUE label; repeatable");
  stream->add_option("--request-id", a->request_id, "Idempotency key (default random)");
  stream
      ->add_option("--batch", a->batch_frames,
                   "Frames per message (fewer when that many would exceed the server's 4 MiB "
                   "message limit)")
      ->capture_default_str()
      ->check(CLI::Range(1, 20000));
  stream->add_flag("--realtime", a->realtime, "Pace the frames at the recording rate");
  stream->add_flag("--wait", a->wait,
                   "Wait for the analysis and print its result (implied by --csv and --plot)");
  AddOutputOptions(stream, a->out,
                   "JSON: the job, or with --wait the result in the analyze --json schema");
  AddRemoteOptions(stream, *remote);
  commands.Add(stream, [remote, a] { return RunStream(*remote, *a); });
}

}  // namespace mocapnoise::cli
