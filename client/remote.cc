#include "remote.h"

#include <fnmatch.h>
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/io.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/v1/noise_analysis_service.grpc.pb.h"
#include "plot.h"
#include "table.h"

namespace mocapnoise::cli {

namespace pb = ::mocapnoise::v1;
using nlohmann::json;

namespace {

// A failed RPC, carried to main() with the exit status it maps to.
class RemoteError : public std::runtime_error {
 public:
  RemoteError(int exit_code, const std::string& what)
      : std::runtime_error(what), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

const char* CodeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::OK:
      return "OK";
    case grpc::CANCELLED:
      return "CANCELLED";
    case grpc::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::ABORTED:
      return "ABORTED";
    case grpc::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::INTERNAL:
      return "INTERNAL";
    case grpc::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

int ExitFor(grpc::StatusCode c) {
  switch (c) {
    case grpc::INVALID_ARGUMENT:
    case grpc::NOT_FOUND:
    case grpc::ALREADY_EXISTS:
    case grpc::FAILED_PRECONDITION:
    case grpc::OUT_OF_RANGE:
      return 2;
    case grpc::UNAVAILABLE:
    case grpc::DEADLINE_EXCEEDED:
    case grpc::UNAUTHENTICATED:
    case grpc::PERMISSION_DENIED:
      return kExitUnreachable;
    case grpc::RESOURCE_EXHAUSTED:
      return kExitBusy;
    default:
      return 1;
  }
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string ReadWhole(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(std::string("cannot read ") + what + " " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool IsLoopbackTarget(const std::string& target) {
  std::string host = target.substr(0, target.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" ||
         host.rfind("127.", 0) == 0;
}

class Client {
 public:
  explicit Client(const RemoteOptions& o) : o_(o) {
    server_ = !o.server.empty() ? o.server : Env("MOCAPNOISE_SERVER");
    if (server_.empty()) server_ = "127.0.0.1:50051";
    std::string token_file = !o.token_file.empty() ? o.token_file : Env("MOCAPNOISE_TOKEN_FILE");
    if (!token_file.empty()) {
      token_ = ReadWhole(token_file, "token file");
      while (!token_.empty() && std::isspace(static_cast<unsigned char>(token_.back()))) {
        token_.pop_back();
      }
    } else {
      token_ = Env("MOCAPNOISE_TOKEN");
    }
    std::string ca = !o.tls_ca.empty() ? o.tls_ca : Env("MOCAPNOISE_TLS_CA");
    std::string cert = !o.tls_cert.empty() ? o.tls_cert : Env("MOCAPNOISE_TLS_CERT");
    std::string key = !o.tls_key.empty() ? o.tls_key : Env("MOCAPNOISE_TLS_KEY");
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(256 << 20);
    args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 60000);
    std::shared_ptr<grpc::ChannelCredentials> creds;
    if (!ca.empty()) {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = ReadWhole(ca, "CA bundle");
      if (!cert.empty()) {
        ssl.pem_cert_chain = ReadWhole(cert, "client certificate");
        ssl.pem_private_key = ReadWhole(key, "client key");
      }
      creds = grpc::SslCredentials(ssl);
    } else if (IsLoopbackTarget(server_)) {
      creds = grpc::experimental::LocalCredentials(LOCAL_TCP);
    } else {
      throw std::invalid_argument("server " + server_ +
                                  " is not on this machine: give --tls-ca (the server's CA) so "
                                  "the connection is encrypted");
    }
    channel_ = grpc::CreateCustomChannel(server_, creds, args);
    stub_ = pb::NoiseAnalysisService::NewStub(channel_);
  }

  // A context with the token and, for unary calls, a deadline.
  std::unique_ptr<grpc::ClientContext> Context(double timeout_s) const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
    if (timeout_s > 0) {
      ctx->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
    }
    return ctx;
  }

  [[noreturn]] void Fail(const grpc::Status& st) const {
    std::string msg = "server " + server_ + ": " + CodeName(st.error_code()) + ": " +
                      report::Escaped(st.error_message());
    if (st.error_code() == grpc::UNAVAILABLE) {
      msg += " (is mocapnoised running there? --server or MOCAPNOISE_SERVER)";
    }
    throw RemoteError(ExitFor(st.error_code()), msg);
  }
  void Check(const grpc::Status& st) const {
    if (!st.ok()) Fail(st);
  }

  pb::NoiseAnalysisService::Stub& stub() { return *stub_; }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const RemoteOptions& options() const { return o_; }

 private:
  RemoteOptions o_;
  std::string server_, token_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<pb::NoiseAnalysisService::Stub> stub_;
};

std::string StateName(pb::JobState s) {
  std::string n = pb::JobState_Name(s);
  return n.rfind("JOB_STATE_", 0) == 0 ? n.substr(10) : n;
}

std::string Iso(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "";
  std::time_t s = t.seconds();
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];  // room for any int fields (the compiler checks the worst case)
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, t.nanos() / 1000000);
  return buf;
}

json JobJson(const pb::Job& j) {
  json out = {
      {"name", j.name()},
      {"state", StateName(j.state())},
      {"room", j.room()},
      {"file_name", j.file_name()},
      {"request_id", j.request_id()},
      {"labels", json(std::map<std::string, std::string>(j.labels().begin(), j.labels().end()))},
      {"progress", j.progress_fraction()},
      {"stage", j.stage()},
      {"attempt", j.attempt()},
      {"size_bytes", j.size_bytes()},
      {"create_time", Iso(j.create_time())},
      {"start_time", Iso(j.start_time())},
      {"end_time", Iso(j.end_time())},
      {"cancel_requested", j.cancel_requested()}};
  out["error"] = j.has_error() ? json{{"code", j.error().code()}, {"message", j.error().message()}}
                               : json(nullptr);
  if (j.frames_received()) out["frames_received"] = j.frames_received();
  if (!j.running_estimates().empty()) {
    json est = json::array();
    for (const auto& e : j.running_estimates()) {
      est.push_back({{"channel", e.channel()},
                     {"tau_s", std::vector<double>(e.tau_s().begin(), e.tau_s().end())},
                     {"adev", std::vector<double>(e.adev().begin(), e.adev().end())}});
    }
    out["running_estimates"] = est;
  }
  return out;
}

void PrintJobLine(const pb::Job& j, std::ostream& out) {
  // Names and messages come from other people's files: escaped before they reach a terminal.
  using report::Escaped;
  out << j.name() << "  " << StateName(j.state()) << "  room " << Escaped(j.room()) << "  "
      << Escaped(j.file_name());
  if (j.state() == pb::JOB_STATE_RUNNING) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "  %.0f%% ", 100 * j.progress_fraction());
    out << buf << Escaped(j.stage());
  }
  if (j.has_error()) out << "  " << j.error().code() << ": " << Escaped(j.error().message());
  out << "\n";
}

bool IsFinal(pb::JobState s) {
  return s == pb::JOB_STATE_SUCCEEDED || s == pb::JOB_STATE_FAILED || s == pb::JOB_STATE_CANCELLED;
}

pb::AnalysisSpec SpecToProto(const report::SpecArgs& a, std::optional<double> rate_hz) {
  report::BuildSpec(a);  // usage errors before anything is sent
  pb::AnalysisSpec s;
  s.set_channels(a.channels);
  s.set_estimators(a.estimators);
  s.set_taus(a.taus);
  s.set_data_type(a.data_type);
  s.set_hampel(a.hampel);
  s.set_confidence(a.confidence);
  s.set_psd(a.psd);
  s.set_totdev_bias_correction(a.totdev_bias_correction);
  s.set_fit(a.fit);
  s.set_weights(a.weights);
  if (a.gm) s.set_gm(*a.gm);
  if (a.sin) s.set_sin(*a.sin);
  s.set_bootstrap(a.bootstrap);
  s.set_seed(a.seed);
  if (rate_hz) s.set_rate_hz(*rate_hz);
  return s;
}

pb::RecordingFormat FormatToProto(const std::string& f) {
  if (f == "auto") return pb::RECORDING_FORMAT_AUTO;
  if (f == "c3d") return pb::RECORDING_FORMAT_C3D;
  if (f == "csv") return pb::RECORDING_FORMAT_CSV;
  if (f == "trc") return pb::RECORDING_FORMAT_TRC;
  if (f == "series") return pb::RECORDING_FORMAT_SERIES;
  throw std::invalid_argument("--format must be auto, c3d, csv, trc or series (got '" + f + "')");
}

std::map<std::string, std::string> ParseLabels(const std::vector<std::string>& labels) {
  std::map<std::string, std::string> out;
  for (const std::string& l : labels) {
    auto eq = l.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw std::invalid_argument("--label must be KEY=VALUE (got '" + l + "')");
    }
    out[l.substr(0, eq)] = l.substr(eq + 1);
  }
  return out;
}

std::string FileName(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// Follows a job until it is final. On a terminal, redraws one progress line on stderr.
pb::Job WaitFinal(Client& c, const std::string& name, double timeout_s, bool show) {
  auto start = std::chrono::steady_clock::now();
  int unavailable = 0;
  while (true) {
    pb::WaitJobRequest req;
    req.set_name(name);
    req.mutable_timeout()->set_seconds(show ? 1 : 30);
    pb::Job job;
    auto ctx = c.Context(show ? 31 : 60);
    grpc::Status st = c.stub().WaitJob(ctx.get(), req, &job);
    if (st.error_code() == grpc::UNAVAILABLE && ++unavailable < 30) {
      std::this_thread::sleep_for(std::chrono::seconds(1));  // server restarting: wait for it
      continue;
    }
    c.Check(st);
    unavailable = 0;
    if (show) {
      std::fprintf(stderr, "\r%s %-9s %3.0f%% %-24.24s", name.c_str(),
                   StateName(job.state()).c_str(), 100 * job.progress_fraction(),
                   job.stage().c_str());
      if (IsFinal(job.state())) std::fprintf(stderr, "\n");
    }
    if (IsFinal(job.state())) return job;
    double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (timeout_s > 0 && waited > timeout_s) {
      throw RemoteError(1, name + " is still " + StateName(job.state()) + " after " +
                               std::to_string(static_cast<int>(timeout_s)) + " s");
    }
  }
}

pb::AnalysisResult FetchResult(Client& c, const std::string& name) {
  pb::GetResultRequest req;
  req.set_name(name);
  pb::AnalysisResult r;
  auto ctx = c.Context(c.options().rpc_timeout_s);
  c.Check(c.stub().GetResult(ctx.get(), req, &r));
  return r;
}

int FinishWithJob(Client& c, const pb::Job& job, bool wait, bool json_out, double wait_timeout_s) {
  if (!wait) {
    if (json_out) {
      std::cout << JobJson(job).dump(1, ' ', true) << "\n";
    } else {
      PrintJobLine(job, std::cout);
    }
    return 0;
  }
  pb::Job done = WaitFinal(c, job.name(), wait_timeout_s, !json_out && isatty(2));
  if (done.state() != pb::JOB_STATE_SUCCEEDED) {
    if (json_out) {
      std::cout << JobJson(done).dump(1, ' ', true) << "\n";
    } else {
      PrintJobLine(done, std::cerr);
    }
    return kExitJobFailed;
  }
  pb::AnalysisResult r = FetchResult(c, done.name());
  if (json_out) {
    std::cout << json::parse(r.analysis_json()).dump(1) << "\n";
  } else {
    PrintJobLine(done, std::cout);
    WriteAnalysisTable(json::parse(r.analysis_json()), std::cout);
  }
  return 0;
}

template <typename F>
int Guard(F&& f) {
  try {
    return f();
  } catch (const RemoteError& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return e.exit_code();
  }
}

}  // namespace

void AddRemoteOptions(CLI::App* cmd, RemoteOptions& o) {
  cmd->add_option("--server", o.server,
                  "mocapnoised address HOST:PORT (env MOCAPNOISE_SERVER; default "
                  "127.0.0.1:50051)");
  cmd->add_option("--token-file", o.token_file,
                  "File holding the bearer token (env MOCAPNOISE_TOKEN_FILE, or the token in "
                  "MOCAPNOISE_TOKEN)");
  cmd->add_option("--tls-ca", o.tls_ca,
                  "CA bundle of the server's certificate (env MOCAPNOISE_TLS_CA)");
  cmd->add_option("--tls-cert", o.tls_cert,
                  "Client certificate for mTLS (env MOCAPNOISE_TLS_CERT)");
  cmd->add_option("--tls-key", o.tls_key, "Client key for mTLS (env MOCAPNOISE_TLS_KEY)");
  cmd->add_option("--rpc-timeout", o.rpc_timeout_s, "Deadline of each short call, s")
      ->capture_default_str();
}

namespace {
constexpr size_t kChunkBytes = size_t{1} << 20;  // the server's limit per chunk

// Uploads one file (resuming a broken upload) and returns the job it created.
pb::Job Upload(Client& c, const SubmitArgs& a,
               const std::map<std::string, std::string>& extra_labels) {
  const RemoteOptions& o = c.options();
  pb::UploadHeader header;
  header.set_file_name(FileName(a.path));
  header.set_format(FormatToProto(a.format));
  *header.mutable_spec() = SpecToProto(a.spec, a.rate_hz);
  header.set_room(a.room);
  auto labels = ParseLabels(a.labels);
  for (const auto& [k, v] : extra_labels) labels.emplace(k, v);
  for (const auto& [k, v] : labels) (*header.mutable_labels())[k] = v;
  uint64_t size = 0;
  // Default request id: the same file with the same request is the same job, so a hook that
  // runs twice (or a client restarted mid-upload) never analyses a recording twice. It needs
  // the file's hash before the header; with a given request id the file is hashed as it is
  // sent (one read of the file instead of two).
  std::string request_id = a.request_id, sha_before;
  if (request_id.empty()) {
    sha_before = api::FileSha256Hex(a.path, &size);
    std::string canon = sha_before + "\n" + a.room + "\n" + header.file_name() + "\n" +
                        std::to_string(header.format()) + "\n" + header.spec().SerializeAsString();
    for (const auto& [k, v] : labels) canon += "\n" + k + "=" + v;
    request_id = api::Sha256Hex(canon).substr(0, 32);
  } else {
    std::error_code ec;
    size = std::filesystem::file_size(a.path, ec);
    if (ec) throw std::invalid_argument("cannot read " + a.path + ": " + ec.message());
  }
  header.set_request_id(request_id);
  // Documented (README): upload_id = first 32 hex digits of sha256("upload:" + request_id).
  header.set_upload_id(api::Sha256Hex("upload:" + request_id).substr(0, 32));
  header.set_expected_size_bytes(size);

  const bool show = !a.json && isatty(2);
  pb::Job job;
  for (int attempt = 1;; ++attempt) {
    uint64_t offset = 0;
    {
      pb::GetUploadRequest req;
      req.set_upload_id(header.upload_id());
      req.set_room(a.room);  // upload ids are scoped by room: probe the room uploaded into
      pb::Upload up;
      auto ctx = c.Context(o.rpc_timeout_s);
      grpc::Status st = c.stub().GetUpload(ctx.get(), req, &up);
      if (st.ok()) {
        offset = up.committed_bytes();
      } else if (st.error_code() != grpc::NOT_FOUND) {
        if (st.error_code() == grpc::UNAVAILABLE && attempt < 5) {
          std::this_thread::sleep_for(std::chrono::seconds(attempt));
          continue;
        }
        c.Fail(st);
      }
    }
    auto ctx = c.Context(0);
    auto writer = c.stub().UploadRecording(ctx.get(), &job);
    pb::UploadRecordingRequest msg;
    *msg.mutable_header() = header;
    bool ok = writer->Write(msg);
    std::ifstream in(a.path, std::ios::binary);
    if (!in) throw std::invalid_argument("cannot read " + a.path);
    // One message whose data string is read into in place: no fresh 1 MiB block per chunk.
    pb::UploadRecordingRequest chunk;
    std::string& data = *chunk.mutable_chunk()->mutable_data();
    api::Sha256 hash;
    auto read_chunk = [&](uint64_t at, uint64_t end) {
      data.resize(static_cast<size_t>(std::min<uint64_t>(kChunkBytes, end - at)));
      in.read(data.data(), static_cast<std::streamsize>(data.size()));
      if (static_cast<size_t>(in.gcount()) != data.size()) {
        throw std::runtime_error(a.path + " shrank while it was uploaded");
      }
      hash.Update(data.data(), data.size());
    };
    for (uint64_t at = 0; at < offset; at += data.size()) read_chunk(at, offset);  // resumed
    uint64_t sent = offset;
    auto last_draw = std::chrono::steady_clock::now();
    while (ok && sent < size) {
      read_chunk(sent, size);
      chunk.mutable_chunk()->set_offset_bytes(sent);
      ok = writer->Write(chunk);
      sent += data.size();
      auto now = std::chrono::steady_clock::now();
      if (show && (now - last_draw > std::chrono::milliseconds(200) || sent == size)) {
        last_draw = now;
        int width = 30, filled = static_cast<int>(width * static_cast<double>(sent) / size);
        std::fprintf(stderr, "\rupload [%s%s] %5.1f%% of %.1f MB", std::string(filled, '#').c_str(),
                     std::string(width - filled, ' ').c_str(), 100.0 * sent / size, size / 1e6);
      }
    }
    if (ok) {
      std::string sha = hash.HexDigest();
      if (!sha_before.empty() && sha != sha_before) {
        throw std::runtime_error(a.path + " changed while it was uploaded");
      }
      pb::UploadRecordingRequest trailer;
      trailer.mutable_trailer()->set_total_size_bytes(size);
      trailer.mutable_trailer()->set_sha256_hex(sha);
      writer->Write(trailer);
    }
    writer->WritesDone();
    grpc::Status st = writer->Finish();
    if (show) std::fprintf(stderr, "\n");
    if (st.ok()) break;
    bool retry =
        (st.error_code() == grpc::UNAVAILABLE || st.error_code() == grpc::ABORTED) && attempt < 5;
    if (!retry) c.Fail(st);
    std::cerr << "mocapnoise: upload interrupted (" << CodeName(st.error_code()) << ": "
              << st.error_message() << "); resuming\n";
    std::this_thread::sleep_for(std::chrono::seconds(attempt));
  }
  return job;
}
}  // namespace

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a) {
  return Guard([&] {
    Client c(o);
    pb::Job job = Upload(c, a, {});
    return FinishWithJob(c, job, a.wait, a.json, a.wait_timeout_s);
  });
}

namespace {
std::atomic<bool> g_stop{false};
void OnStopSignal(int) { g_stop = true; }

// KEY=VALUE lines of FILE.labels next to a recording ('#' starts a comment).
std::map<std::string, std::string> SidecarLabels(const std::filesystem::path& file) {
  std::map<std::string, std::string> out;
  std::ifstream in(file.string() + ".labels");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.empty()) continue;
    auto eq = line.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw std::invalid_argument(file.string() + ".labels:" + std::to_string(n) +
                                  ": expected KEY=VALUE, found '" + line + "'");
    }
    out[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return out;
}
}  // namespace

int RunWatchDir(const RemoteOptions& o, const WatchDirArgs& a) {
  namespace fs = std::filesystem;
  return Guard([&] {
    if (!fs::is_directory(a.dir)) throw std::invalid_argument(a.dir + " is not a directory");
    Client c(o);
    const fs::path state_path = a.state_file.empty()
                                    ? fs::path(a.dir) / ".mocapnoise-submitted.jsonl"
                                    : fs::path(a.state_file);
    // file name, size, mtime -> done. A file replaced by another recording is submitted again.
    auto key = [](const std::string& name, uint64_t size, int64_t mtime) {
      return name + "\n" + std::to_string(size) + "\n" + std::to_string(mtime);
    };
    std::set<std::string> done;
    {
      std::ifstream in(state_path);
      std::string line;
      while (std::getline(in, line)) {
        try {
          json j = json::parse(line);
          done.insert(key(j.at("file"), j.at("size"), j.at("mtime_ns")));
        } catch (const std::exception&) {
          // A line cut by a crash: its file is submitted again, which the request id makes safe.
        }
      }
    }
    std::ofstream state(state_path, std::ios::app);
    if (!state) throw std::invalid_argument("cannot write the state file " + state_path.string());
    signal(SIGINT, OnStopSignal);
    signal(SIGTERM, OnStopSignal);
    struct Seen {
      uint64_t size;
      int64_t mtime;
      std::chrono::steady_clock::time_point since;
    };
    std::map<std::string, Seen> settling;
    std::cerr << "mocapnoise: watching " << a.dir << " for " << a.pattern << "\n";
    while (!g_stop) {
      auto now = std::chrono::steady_clock::now();
      std::set<std::string> present;
      for (const auto& e : fs::directory_iterator(a.dir)) {
        std::string name = e.path().filename().string();
        if (!e.is_regular_file() || name.starts_with(".") || name.ends_with(".labels") ||
            fnmatch(a.pattern.c_str(), name.c_str(), 0) != 0) {
          continue;
        }
        std::error_code ec;
        uint64_t size = e.file_size(ec);
        auto mtime = fs::last_write_time(e.path(), ec).time_since_epoch();
        if (ec) continue;
        int64_t mtime_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(mtime).count();
        std::string k = key(name, size, mtime_ns);
        if (done.count(k)) continue;
        present.insert(name);
        auto it = settling.find(name);
        if (it == settling.end() || it->second.size != size || it->second.mtime != mtime_ns) {
          settling[name] = {size, mtime_ns, now};
          continue;
        }
        if (now - it->second.since < std::chrono::duration<double>(a.settle_s)) continue;
        SubmitArgs s = a.submit;
        s.path = e.path().string();
        json line = {{"file", name}, {"size", size}, {"mtime_ns", mtime_ns}};
        try {
          pb::Job job = Upload(c, s, SidecarLabels(e.path()));
          line["job"] = job.name();
          if (a.json) {
            std::cout << JobJson(job).dump(-1, ' ', true) << "\n" << std::flush;
          } else {
            std::cout << "submitted " << name << " -> " << job.name() << "\n" << std::flush;
          }
        } catch (const RemoteError& err) {
          if (err.exit_code() != 2) {  // unreachable, busy: try again at the next scan
            std::cerr << "mocapnoise: " << name << ": " << err.what() << " (will retry)\n";
            settling.erase(name);
            continue;
          }
          line["error"] = err.what();
          std::cerr << "mocapnoise: " << name << " rejected: " << err.what() << "\n";
        } catch (const std::invalid_argument& err) {
          line["error"] = err.what();
          std::cerr << "mocapnoise: " << name << " rejected: " << err.what() << "\n";
        }
        state << line.dump() << "\n" << std::flush;
        done.insert(k);
        settling.erase(name);
      }
      for (auto it = settling.begin(); it != settling.end();) {
        it = present.count(it->first) ? std::next(it) : settling.erase(it);
      }
      if (a.once && settling.empty()) break;
      std::this_thread::sleep_for(std::chrono::duration<double>(a.interval_s));
    }
    return 0;
  });
}

int RunStream(const RemoteOptions& o, const StreamArgs& a) {
  return Guard([&] {
    Client c(o);
    const bool from_stdin = a.path == "-";
    Recording rec;
    std::vector<std::string> markers;
    double rate_hz = 0;
    if (from_stdin) {
      // Live: frames are sent as they arrive on stdin, not after it ends.
      if (a.markers.empty()) throw std::invalid_argument("stream -: give --markers A,B,...");
      if (!a.rate_hz || !(*a.rate_hz > 0)) throw std::invalid_argument("stream -: give --rate HZ");
      markers = a.markers;
      rate_hz = *a.rate_hz;
    } else {
      ReadOptions ro;
      auto f = ParseFormat(a.format);
      if (!f) throw std::invalid_argument("--format must be auto, c3d, csv, trc or series");
      ro.format = *f;
      ro.rate_hz = a.rate_hz;
      rec = ReadRecording(a.path, ro);
      if (rec.markers.empty()) throw std::invalid_argument(a.path + ": no markers to stream");
      for (const auto& m : rec.markers) markers.push_back(m.label);
      rate_hz = rec.rate_hz;
    }
    pb::StreamHeader h;
    std::string name = a.name.empty() ? (from_stdin ? "stdin" : FileName(a.path)) : a.name;
    h.set_name(name);
    h.set_room(a.room);
    h.set_rate_hz(rate_hz);
    for (const auto& m : markers) h.add_markers(m);
    *h.mutable_spec() = SpecToProto(a.spec, std::nullopt);
    for (const auto& [k, v] : ParseLabels(a.labels)) (*h.mutable_labels())[k] = v;
    std::string request_id = a.request_id;
    if (request_id.empty()) {
      unsigned char r[16];
      std::ifstream("/dev/urandom", std::ios::binary).read(reinterpret_cast<char*>(r), 16);
      request_id = api::HexEncode(std::string_view(reinterpret_cast<const char*>(r), 16));
    }
    h.set_request_id(request_id);
    pb::Job job;
    auto ctx = c.Context(0);
    auto writer = c.stub().StreamSamples(ctx.get(), &job);
    pb::StreamSamplesRequest msg;
    *msg.mutable_header() = h;
    bool ok = writer->Write(msg);
    const double nan = std::nan("");
    // The server takes messages of at most 4 MiB: with many markers a batch is cut to fit
    // (the frames and their order are the same; only the number of messages changes).
    const size_t batch_frames =
        std::min<size_t>(static_cast<size_t>(a.batch_frames),
                         std::max<size_t>(1, ((size_t{4} << 20) - 4096) / (24 * markers.size())));
    if (from_stdin) {
      const size_t per_frame = 3 * markers.size();
      uint64_t sent = 0, line_no = 0;
      pb::StreamSamplesRequest batch;
      auto flush = [&] {
        if (batch.frames().positions_mm_size() == 0) return;
        batch.mutable_frames()->set_first_frame(sent);
        sent += batch.frames().positions_mm_size() / per_frame;
        ok = writer->Write(batch);
        batch.Clear();
      };
      std::string line;
      while (ok && std::getline(std::cin, line)) {
        ++line_no;
        if (line.empty() || line[0] == '#') continue;
        // Comma-separated (empty field = occluded) or whitespace-separated; "nan" = occluded.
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
            values.push_back(nan);
            continue;
          }
          char* stop = nullptr;
          double v = std::strtod(field.c_str(), &stop);
          if (!stop || *stop != '\0' || !std::isfinite(v)) {
            ctx->TryCancel();
            throw std::invalid_argument("stdin:" + std::to_string(line_no) +
                                        ": expected a number, found '" + field + "'");
          }
          values.push_back(v);
        }
        if (values.size() != per_frame) {
          ctx->TryCancel();
          throw std::invalid_argument("stdin:" + std::to_string(line_no) + ": expected " +
                                      std::to_string(per_frame) + " values (x,y,z of " +
                                      std::to_string(markers.size()) + " marker(s)), found " +
                                      std::to_string(values.size()));
        }
        for (double v : values) batch.mutable_frames()->add_positions_mm(v);
        // Send when the batch is full or nothing more is waiting (a live source).
        if (static_cast<size_t>(batch.frames().positions_mm_size()) >= batch_frames * per_frame ||
            std::cin.rdbuf()->in_avail() <= 0) {
          flush();
        }
      }
      if (ok) flush();
    }
    const auto start = std::chrono::steady_clock::now();
    for (size_t f0 = 0; !from_stdin && ok && f0 < rec.frames; f0 += batch_frames) {
      size_t f1 = std::min(rec.frames, f0 + batch_frames);
      pb::StreamSamplesRequest batch;
      auto* fb = batch.mutable_frames();
      fb->set_first_frame(f0);
      fb->mutable_positions_mm()->Reserve(static_cast<int>((f1 - f0) * 3 * rec.markers.size()));
      for (size_t f = f0; f < f1; ++f) {
        for (const auto& m : rec.markers) {
          bool v = m.valid(f);
          fb->add_positions_mm(v ? m.x[f] : nan);
          fb->add_positions_mm(v ? m.y[f] : nan);
          fb->add_positions_mm(v ? m.z[f] : nan);
        }
      }
      if (a.realtime) {
        std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<int64_t>(
                                                  1e6 * static_cast<double>(f0) / rec.rate_hz)));
      }
      ok = writer->Write(batch);
    }
    writer->WritesDone();
    c.Check(writer->Finish());
    return FinishWithJob(c, job, a.wait, a.json, 0);
  });
}

int RunStatus(const RemoteOptions& o, const std::string& name, bool json_out) {
  return Guard([&] {
    Client c(o);
    pb::GetJobRequest req;
    req.set_name(name);
    pb::Job job;
    auto ctx = c.Context(o.rpc_timeout_s);
    c.Check(c.stub().GetJob(ctx.get(), req, &job));
    if (json_out) {
      std::cout << JobJson(job).dump(1, ' ', true) << "\n";
    } else {
      PrintJobLine(job, std::cout);
    }
    return 0;
  });
}

int RunWatch(const RemoteOptions& o, const std::string& name, bool json_out) {
  return Guard([&] {
    Client c(o);
    pb::WatchJobRequest req;
    req.set_name(name);
    auto ctx = c.Context(0);
    auto reader = c.stub().WatchJob(ctx.get(), req);
    pb::JobEvent ev;
    pb::Job last;
    while (reader->Read(&ev)) {
      last = ev.job();
      if (json_out) {
        std::cout << JobJson(last).dump(-1, ' ', true) << "\n" << std::flush;
      } else {
        PrintJobLine(last, std::cout);
        std::cout.flush();
      }
    }
    c.Check(reader->Finish());
    if (last.state() == pb::JOB_STATE_SUCCEEDED) return 0;
    return IsFinal(last.state()) ? kExitJobFailed : 1;
  });
}

int RunResult(const RemoteOptions& o, const std::string& name, bool json_out, bool csv,
              const std::string& plot) {
  return Guard([&] {
    if (json_out && csv) throw std::invalid_argument("give --json or --csv, not both");
    Client c(o);
    pb::AnalysisResult r = FetchResult(c, name);
    json j = json::parse(r.analysis_json());
    if (!plot.empty()) {
      std::ofstream svg(plot, std::ios::trunc);
      if (!svg) throw std::runtime_error("cannot write " + plot);
      svg << PlotSvg(j);
    }
    if (json_out) {
      std::cout << j.dump(1) << "\n";
    } else if (csv) {
      WriteAnalysisCsv(j, std::cout);
    } else {
      WriteAnalysisTable(j, std::cout);
    }
    return 0;
  });
}

int RunList(const RemoteOptions& o, const std::string& room, const std::string& state,
            const std::string& label, int limit, bool json_out) {
  return Guard([&] {
    Client c(o);
    pb::ListJobsRequest req;
    req.set_room(room);
    if (!state.empty()) {
      pb::JobState s;
      std::string upper;
      for (char ch : state) upper.push_back(static_cast<char>(std::toupper(ch)));
      if (!pb::JobState_Parse("JOB_STATE_" + upper, &s)) {
        throw std::invalid_argument(
            "--state must be QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED or RECEIVING");
      }
      req.set_state(s);
    }
    req.set_label(label);
    json all = json::array();
    int printed = 0;
    while (printed < limit) {
      req.set_page_size(std::min(limit - printed, 1000));
      pb::ListJobsResponse resp;
      auto ctx = c.Context(o.rpc_timeout_s);
      c.Check(c.stub().ListJobs(ctx.get(), req, &resp));
      for (const auto& j : resp.jobs()) {
        if (json_out) {
          all.push_back(JobJson(j));
        } else {
          PrintJobLine(j, std::cout);
        }
        ++printed;
      }
      if (resp.next_page_token().empty()) break;
      req.set_page_token(resp.next_page_token());
    }
    if (json_out) std::cout << all.dump(1, ' ', true) << "\n";
    return 0;
  });
}

int RunCancel(const RemoteOptions& o, const std::string& name, bool json_out) {
  return Guard([&] {
    Client c(o);
    pb::CancelJobRequest req;
    req.set_name(name);
    pb::Job job;
    auto ctx = c.Context(o.rpc_timeout_s);
    c.Check(c.stub().CancelJob(ctx.get(), req, &job));
    if (json_out) {
      std::cout << JobJson(job).dump(1, ' ', true) << "\n";
    } else {
      PrintJobLine(job, std::cout);
    }
    return 0;
  });
}

int RunServerStatus(const RemoteOptions& o, bool json_out) {
  return Guard([&] {
    Client c(o);
    pb::ServerStatus s;
    auto ctx = c.Context(o.rpc_timeout_s);
    c.Check(c.stub().GetServerStatus(ctx.get(), pb::GetServerStatusRequest(), &s));
    json by_state(
        std::map<std::string, int64_t>(s.jobs_by_state().begin(), s.jobs_by_state().end()));
    if (json_out) {
      std::cout << json{{"version", s.version()},
                        {"uptime_s", s.uptime().seconds() + s.uptime().nanos() * 1e-9},
                        {"queue_depth", s.queue_depth()},
                        {"workers", s.workers()},
                        {"workers_busy", s.workers_busy()},
                        {"jobs_by_state", by_state}}
                       .dump(1)
                << "\n";
    } else {
      std::cout << "mocapnoised " << s.version() << ", up " << s.uptime().seconds() << " s, "
                << s.queue_depth() << " queued, " << s.workers_busy() << "/" << s.workers()
                << " workers busy, jobs " << by_state.dump() << "\n";
    }
    return 0;
  });
}

int RunHealth(const RemoteOptions& o, const std::string& service) {
  return Guard([&] {
    Client c(o);
    auto stub = grpc::health::v1::Health::NewStub(c.channel());
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    auto ctx = c.Context(std::min(o.rpc_timeout_s, 10.0));
    c.Check(stub->Check(ctx.get(), req, &resp));
    std::string status = grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status());
    std::cout << status << "\n";
    return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : kExitUnreachable;
  });
}

}  // namespace mocapnoise::cli
