// mocapnoised: the lab's analysis server. See README "Running a lab server".
//   mocapnoised --listen ADDR --data-dir DIR [--workers N] [--tokens FILE]
//               [--tls-cert F --tls-key F [--tls-client-ca F]] [--config FILE]
// Exit status: 0 after a clean shutdown, 2 bad configuration, 1 other failure (the statuses
// and mapping of mocapnoise/error.h, which the CLI shares).

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <signal.h>  // NOLINT(modernize-deprecated-headers): POSIX signals, not <csignal>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "accept_guard.h"
#include "auth.h"
#include "config.h"
#include "crash_blame.h"
#include "data_dir_lock.h"
#include "disk_reserve.h"
#include "health_port.h"
#include "jobs.h"
#include "listener_watch.h"
#include "metrics.h"
#include "mocapnoise/api/heap_tuning.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/api/loopback.h"
#include "mocapnoise/error.h"
#include "mocapnoise/threads.h"
#include "mocapnoise/version.h"
#include "room_baseline.h"
#include "service.h"
#include "store/pg_job_store.h"
#include "store/sqlite_job_store.h"
#include "stream_estimator.h"
#include "web/web_server.h"
#include "without_reflection.h"

extern char** environ;

namespace {

// How long before the end of the drain open streams are ended (EndOpenStreams).
constexpr std::chrono::milliseconds kStreamEndMargin{500};

using namespace mocapnoise::server;
using mocapnoise::ConfigError;

constexpr char kServiceName[] = "mocapnoise.v1.NoiseAnalysisService";
// Serve's result when the process should replace itself (execv) and serve again.
constexpr int kRestartInPlace = -1;

// A full disk must not keep the server from starting: unfinished uploads (resumable, but
// the least valuable bytes on the volume) go first, so the store can write again.
void ReclaimSpoolIfFull(const ServerConfig& c) {
  const std::optional<uint64_t> free_bytes = FreeDiskBytes(c.data_dir);
  if (!free_bytes || *free_bytes >= (c.min_free_disk_mb << 20)) return;
  int removed = 0;
  std::error_code ec;
  for (const auto& e :
       std::filesystem::directory_iterator(std::filesystem::path(c.data_dir) / "uploads", ec)) {
    if (e.path().extension() == ".part" && std::filesystem::remove(e.path(), ec)) ++removed;
  }
  spdlog::warn(
      "data directory {} has {} MiB free (reserve {} MiB): removed {} unfinished "
      "upload(s) to start",
      c.data_dir, *free_bytes >> 20, c.min_free_disk_mb, removed);
}

std::string ReadFile(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(std::string("cannot read ") + what + " " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::shared_ptr<grpc::ServerCredentials> Credentials(
    const ServerConfig& c, const std::shared_ptr<const TokenTable>& tokens, Metrics& metrics) {
  std::shared_ptr<grpc::ServerCredentials> creds;
  if (!c.tls_cert.empty()) {
    grpc::SslServerCredentialsOptions opts(
        c.tls_client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
    opts.pem_key_cert_pairs.push_back(
        {ReadFile(c.tls_key, "TLS key"), ReadFile(c.tls_cert, "TLS certificate")});
    if (!c.tls_client_ca.empty()) opts.pem_root_certs = ReadFile(c.tls_client_ca, "client CA");
    creds = grpc::SslServerCredentials(opts);
  } else {
    // Loopback only (checked by the caller). Local credentials rather than insecure ones: they
    // accept an AuthMetadataProcessor (insecure credentials abort on one) and refuse peers that
    // are not on this machine.
    creds = grpc::experimental::LocalServerCredentials(LOCAL_TCP);
  }
  if (tokens) creds->SetAuthMetadataProcessor(MakeTokenProcessor(tokens, &metrics));
  return creds;
}

// Off loopback the API needs TLS and tokens: plaintext without authentication is for
// development on 127.0.0.1 only.
std::shared_ptr<const TokenTable> LoadTokensAndCheckExposure(const ServerConfig& c) {
  const bool loopback = mocapnoise::api::IsLoopbackAddress(c.listen);
  std::shared_ptr<const TokenTable> tokens;
  if (!c.tokens.empty()) tokens = std::make_shared<TokenTable>(TokenTable::Load(c.tokens));
  if (!loopback && c.tls_cert.empty()) {
    throw ConfigError("listen " + c.listen +
                      " is not a loopback address: give --tls-cert and --tls-key "
                      "(plaintext is for development on 127.0.0.1 only)");
  }
  if (!loopback && !tokens) {
    throw ConfigError("listen " + c.listen +
                      " is not a loopback address: give --tokens (serving without "
                      "authentication is for development on 127.0.0.1 only)");
  }
  return tokens;
}

std::string NodeName() {
  char host[256] = "host";
  gethostname(host, sizeof host - 1);
  return std::string(host) + ":" + std::to_string(getpid());
}

struct OpenedStore {
  std::unique_ptr<JobStore> store;
  PgJobStore* pg = nullptr;  // set when the store is shared by replicas
};

OpenedStore OpenStore(const ServerConfig& c, const std::string& node) {
  OpenedStore out;
  if (c.store == "sqlite") {
    out.store = std::make_unique<SqliteJobStore>(
        (std::filesystem::path(c.data_dir) / "jobs.db").string(), c.max_attempts, c.lease_s);
  } else {
    auto p = std::make_unique<PgJobStore>(c.store, node, c.max_attempts, c.lease_s);
    out.pg = p.get();
    out.store = std::move(p);
    spdlog::info("store: PostgreSQL {} (node {})", RedactDsn(c.store), node);
  }
  return out;
}

// Where this process records the job it dies of, and the suspects of the run before it. SQLite
// (one process): one file, read and removed at start. PostgreSQL (replicas, a shared data
// directory): a file per process, read by whichever replica rescues its expired leases.
CrashSuspects SetUpCrashBlame(const std::string& data_dir, const std::string& node,
                              PgJobStore* pg) {
  const std::filesystem::path data(data_dir);
  if (!pg) {
    const std::string path = (data / "crash-blame").string();
    CrashSuspects suspects = TakeCrashSuspects(path);
    InstallCrashBlame(path);
    return suspects;
  }
  const std::string dir = (data / "crash-blame.d").string();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) spdlog::warn("crash blame: cannot create {}: {}", dir, ec.message());
  SweepBlameFiles(dir, std::chrono::hours(24 * 7));
  InstallCrashBlame(BlameFileFor(dir, node));
  pg->SetCrashBlame([dir](const std::string& owner_node, int64_t job_id) {
    return ReadCrashSuspects(BlameFileFor(dir, owner_node)).Suspects(job_id);
  });
  return {};
}

// Jobs the last stop interrupted go back to the queue; those that were running when the
// process crashed (the suspects) spend an attempt.
void RequeueInterrupted(JobStore& store, const CrashSuspects& suspects,
                        const std::function<bool()>& free_reserve) {
  try {
    int requeued = RetryIfDiskFull(free_reserve, [&] {
      return store.RecoverInterrupted([&](int64_t id) { return suspects.Suspects(id); });
    });
    if (requeued) spdlog::info("re-queued {} job(s) interrupted by the last stop", requeued);
  } catch (const StoreError& e) {
    // Serve reads anyway; the jobs stay RUNNING until a later start or lease rescue.
    spdlog::error("recovering interrupted jobs failed: {}", e.what());
  }
}

WorkerOptions WorkerOptionsFor(const ServerConfig& c, Metrics& metrics, const std::string& node,
                               std::function<bool()> free_reserve) {
  WorkerOptions wo;
  wo.metrics = &metrics;
  wo.node = node;
  wo.lease = std::chrono::milliseconds(static_cast<int64_t>(c.lease_s * 1000));
  wo.max_rate_hz = c.max_rate_hz;
  wo.max_channels = static_cast<size_t>(c.max_channels);
  wo.max_job_memory_bytes = c.max_job_memory_mb << 20;
  wo.max_result_bytes = c.max_result_mb << 20;
  wo.free_disk_reserve = std::move(free_reserve);
  wo.workers = mocapnoise::ResolveThreads(c.workers);  // 0: one per core
  return wo;
}

ServiceOptions ServiceOptionsFor(const ServerConfig& c, std::shared_ptr<const TokenTable> tokens,
                                 Metrics& metrics) {
  ServiceOptions so;
  so.data_dir = c.data_dir;
  so.tokens = std::move(tokens);
  so.max_upload_bytes = c.max_upload_mb << 20;
  so.max_stream_frames = c.max_stream_frames;
  so.max_queued = c.max_queued;
  so.max_stream_bytes = c.max_stream_mb << 20;
  so.max_streams_bytes = c.max_streams_mb << 20;
  so.stream_cache_bytes = c.stream_cache_mb << 20;
  so.stream_cache_idle =
      std::chrono::milliseconds(static_cast<int64_t>(c.stream_cache_idle_s * 1000));
  so.max_rate_hz = c.max_rate_hz;
  so.idle_timeout = std::chrono::milliseconds(static_cast<int64_t>(c.idle_timeout_s * 1000));
  so.max_uploads = c.max_uploads;
  so.max_uploads_per_room = c.max_uploads_per_room;
  so.min_free_disk_bytes = c.min_free_disk_mb << 20;
  so.metrics = &metrics;
  so.upload_ttl_s = static_cast<int64_t>(c.upload_ttl_h * 3600);
  return so;
}

std::unique_ptr<grpc::Server> StartGrpcServer(const ServerConfig& c,
                                              NoiseAnalysisServiceImpl& service,
                                              const std::shared_ptr<const TokenTable>& tokens,
                                              Metrics& metrics) {
  grpc::EnableDefaultHealthCheckService(true);
  if (c.reflection) grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(c.listen, Credentials(c, tokens, metrics), &port);
  builder.RegisterService(&service);
  if (!c.reflection) builder.SetOption(WithoutReflection());
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(metrics.InterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.SetMaxReceiveMessageSize(4 << 20);
  // gRPC binds with SO_REUSEPORT by default: a second server on the same port would start and
  // take half the connections. Refuse instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 30000);
  // Silent TCP connections hold a descriptor each: closed if the handshake (and the client's
  // SETTINGS) does not come in time. gRPC's default is 120 s.
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS,
                             static_cast<int>(c.handshake_timeout_s * 1000));
  if (c.max_connection_idle_s > 0) {
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS,
                               static_cast<int>(std::min(c.max_connection_idle_s * 1000, 2e9)));
  }
  if (c.max_connection_age_s > 0) {
    // GOAWAY after the age, with a grace for calls in flight (a long upload gets 10 min).
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS,
                               static_cast<int>(c.max_connection_age_s * 1000));
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS, 600000);
  }
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) throw mocapnoise::Error("cannot listen on " + c.listen);
  server->GetHealthCheckService()->SetServingStatus(kServiceName, true);
  return server;
}

// The web interface (--web-listen), or null when off.
std::unique_ptr<web::WebServer> StartWebServer(const ServerConfig& c,
                                               const std::shared_ptr<const TokenTable>& tokens,
                                               JobStore& store, JobEvents& events, WorkerPool& pool,
                                               grpc::Server& server, Metrics& metrics,
                                               NoiseAnalysisServiceImpl& service) {
  if (c.web_listen.empty()) return nullptr;
  auto web_server = std::make_unique<web::WebServer>(
      web::WebOptions{
          .listen = c.web_listen,
          .tls_cert = c.tls_cert,
          .tls_key = c.tls_key,
          .tls_client_ca = c.tls_client_ca,
          .tokens = tokens,
          .service = server.InProcessChannel(grpc::ChannelArguments()),
          .max_upload_bytes = c.max_upload_mb << 20,
          .metrics = &metrics,
          .live_frames = [&service](int64_t id) { return service.estimator().FramesReceived(id); }},
      store, events, pool);
  spdlog::info("web interface on {}://{} (port {})", c.tls_cert.empty() ? "http" : "https",
               c.web_listen, web_server->port());
  return web_server;
}

// Gauges read at each scrape: jobs by state, queue depth, busy workers; with a shared store
// (`shared`: replicas), the rooms' check gauges as the store has them (StoredCheckRefresher).
void ReportJobGauges(Metrics& metrics, JobStore& store, WorkerPool& pool,
                     const MemoryBudget& stream_memory, const BlockCache& stream_cache,
                     bool shared) {
  auto refresher = shared ? std::make_shared<StoredCheckRefresher>() : nullptr;
  metrics.SetGaugeSource([&store, &pool, &stream_memory, &stream_cache, refresher](Metrics& m) {
    if (refresher) refresher->Refresh(store, m);
    auto counts = store.CountByState("");
    for (mocapnoise::v1::JobState s : mocapnoise::api::JobStates()) {
      const std::string st = mocapnoise::api::JobStateName(s);
      auto it = counts.find(st);
      m.SetJobs(st, it == counts.end() ? 0 : static_cast<double>(it->second));
    }
    auto q = counts.find(JobStateName(JobState::kQueued));
    m.SetQueueDepth(q == counts.end() ? 0 : static_cast<double>(q->second));
    m.SetWorkersBusy(pool.busy());
    m.SetStreamMemory(static_cast<double>(stream_memory.held_bytes()));
    m.SetStreamCache(static_cast<double>(stream_cache.held_bytes()));
  });
}

// The admin HTTP port when --admin-listen is set (null otherwise).
std::unique_ptr<AdminServer> StartAdminServer(const ServerConfig& c, const AdminToken& token,
                                              Metrics& metrics, const std::atomic<bool>& ready) {
  if (c.admin_listen.empty()) return nullptr;
  auto admin = std::make_unique<AdminServer>(
      c.admin_listen, metrics, [&ready] { return ready.load(); }, token);
  spdlog::info("admin HTTP on {} (port {}): /metrics{} /healthz /readyz", c.admin_listen,
               admin->port(), token.required() ? " (bearer token)" : "");
  return admin;
}

void LogListening(const ServerConfig& c, int workers, const TokenTable* tokens) {
  spdlog::info(
      "mocapnoised listening on {} ({}), data in {}, {} worker(s)", c.listen,
      !c.tls_cert.empty() ? (c.tls_client_ca.empty() ? "TLS" : "mTLS") : "plaintext, loopback only",
      c.data_dir, workers);
  if (!tokens) {
    spdlog::warn("no --tokens: every caller on this machine is admin (development mode)");
  } else {
    spdlog::info("{} token(s) loaded from {}", tokens->size(), c.tokens);
  }
}

// Blocks the signals that stop the server; called before any gRPC thread exists, so that only
// WaitForStopSignal's thread receives them.
sigset_t BlockStopSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGUSR1);  // the listener died (WatchGrpcListener)
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// Waits for a stop signal; true when it is the dead listener's (restart in place).
bool WaitForStopSignal(const sigset_t& signals, long fd_limit, double drain_s) {
  int sig = 0;
  sigwait(&signals, &sig);
  const bool restart = sig == SIGUSR1;
  if (restart) {
    const long open_fds = OpenDescriptors();  // -1: not even /proc/self/fd could be opened
    spdlog::error(
        "the gRPC listener stopped accepting connections ({} of {} descriptors open); draining "
        "and restarting in place",
        open_fds < 0 ? std::string("all") : std::to_string(open_fds), fd_limit);
  }
  spdlog::info("signal {}: draining (up to {} s)", sig, drain_s);
  return restart;
}

// Raises the descriptor limit and bounds connections by it; returns the limit. Connections
// beyond the descriptor budget are closed at accept, so the listener never meets EMFILE and
// files (spool, store) keep descriptors of their own.
long GuardConnections(const ServerConfig& c) {
  const long fd_limit = RaiseDescriptorLimit();
  const long fd_reserve = DescriptorReserve(fd_limit, c.max_uploads);
  GuardAccepts(fd_limit, fd_reserve);
  spdlog::info("connections accepted while fewer than {} of {} descriptors are open",
               fd_limit - fd_reserve, fd_limit);
  return fd_limit;
}

// Ended streams' kept blocks go back to the system once idle (block_cache.h), whether or not
// another stream comes: checked every tenth of the idle time, at least once a second.
std::chrono::steady_clock::duration StreamCacheTrimPeriod(const ServiceOptions& o) {
  return std::max<std::chrono::steady_clock::duration>(
      std::chrono::milliseconds(100), std::min<std::chrono::steady_clock::duration>(
                                          std::chrono::seconds(1), o.stream_cache_idle / 10));
}

// Stops the gRPC server, letting calls finish for `drain`. Streams get the drain to close;
// those still open end a little before gRPC would cancel them, so their clients read why
// (ABORTED, the job FAILED) instead of "Cancelling all calls".
void ShutdownWithin(grpc::Server& server, Timer& timer, NoiseAnalysisServiceImpl& service,
                    std::chrono::milliseconds drain) {
  timer.RunAt(std::chrono::steady_clock::now() + drain - std::min(drain / 2, kStreamEndMargin),
              [&service] { service.EndOpenStreams(); });
  server.Shutdown(std::chrono::system_clock::now() + drain);
}

int Serve(const ServerConfig& c) {
  const sigset_t signals = BlockStopSignals();
  const long fd_limit = GuardConnections(c);
  WatchGrpcListener([] { kill(getpid(), SIGUSR1); });

  const std::shared_ptr<const TokenTable> tokens = LoadTokensAndCheckExposure(c);
  const AdminToken admin_token =
      c.admin_token_file.empty() ? AdminToken() : AdminToken::FromFile(c.admin_token_file);
  std::filesystem::create_directories(c.data_dir);
  std::optional<DataDirLock> data_dir_lock;
  if (c.store == "sqlite") data_dir_lock.emplace(c.data_dir);
  ReclaimSpoolIfFull(c);
  // Half the free-disk reserve (at most 16 MiB) is held in a file, given back when the disk fills.
  DiskReserve reserve((std::filesystem::path(c.data_dir) / "disk-reserve").string(),
                      std::min<uint64_t>(c.min_free_disk_mb << 19, uint64_t{16} << 20));
  const std::function<bool()> free_reserve = [&reserve] { return reserve.Release(); };
  // Readiness: false until the store is migrated and the API listens, false again on drain.
  // The health-only port answers from the start, so probes see NOT_SERVING (not a refused
  // connection) while a replica waits for PostgreSQL migrations.
  std::atomic<bool> ready{false};
  std::unique_ptr<HealthPort> health_port;
  if (!c.health_listen.empty()) {
    health_port = std::make_unique<HealthPort>(
        c.health_listen, [&](const std::string& service) { return service.empty() || ready; });
    spdlog::info("plaintext health-only port on {}", c.health_listen);
  }

  const std::string node = NodeName();
  OpenedStore opened = OpenStore(c, node);
  JobStore& store = *opened.store;
  PgJobStore* const pg = opened.pg;
  RequeueInterrupted(store, SetUpCrashBlame(c.data_dir, node, pg), free_reserve);
  Metrics metrics;
  if (tokens) metrics.SetCheckRooms(tokens->Rooms());
  RestoreRoomChecks(store, metrics);
  JobEvents events;
  Timer timer;
  const WorkerOptions wo = WorkerOptionsFor(c, metrics, node, free_reserve);
  WorkerPool pool(store, events, wo);
  NoiseAnalysisServiceImpl service(store, events, pool, timer,
                                   ServiceOptionsFor(c, tokens, metrics));
  // With a shared store the data directory is shared too: spare files younger than an hour,
  // which may belong to another replica's upload in flight.
  try {
    service.SweepSpool(pg ? std::chrono::hours(1) : std::chrono::hours(0));
  } catch (const std::exception& e) {
    spdlog::error("sweeping the spool failed: {}", e.what());
  }
  // The LISTEN thread calls into events and pool: stop it before they go.
  struct StopListening {
    PgJobStore* pg;
    ~StopListening() {
      if (pg) pg->StopListening();
    }
  } stop_listening{pg};
  if (pg) {
    pg->Listen(
        [&events, &service](int64_t id) {
          events.Publish(id);
          service.CheckOpenStream(id);  // CancelJob on another replica ends a stream open here
        },
        [&pool] { pool.Wake(); });
    // NOTIFY is a hint: watchers also re-read their jobs every 2 s.
    timer.RunEvery(std::chrono::seconds(2), [&events] { events.PublishSubscribed(); });
    // The open streams' leases, renewed every third of --lease-s: another replica ends them
    // only once this one has stopped.
    timer.RunEvery(std::chrono::milliseconds(static_cast<int64_t>(c.lease_s * 1000 / 3)),
                   [&service] { service.KeepStreamsReceiving(); });
  }
  timer.RunEvery(StreamCacheTrimPeriod(service.options()),
                 [&service] { service.stream_blocks().Trim(); });
  // Abandoned uploads expire, and the disk reserve is refilled once the disk has room again.
  timer.RunEvery(std::chrono::minutes(10), [&service, &reserve, &c] {
    try {
      service.ExpireUploads();
      service.SweepEndedStreams();
    } catch (const std::exception& e) {
      spdlog::error("expiring uploads: {}", e.what());
    }
    reserve.Refill(c.min_free_disk_mb << 20);
  });

  // The admin port is bound before the gRPC port accepts, so that a caller who waits for the
  // gRPC port (a probe, a test, a deploy script) finds /metrics and /healthz already there.
  ReportJobGauges(metrics, store, pool, service.stream_memory(), service.stream_blocks(),
                  pg != nullptr);
  std::unique_ptr<AdminServer> admin = StartAdminServer(c, admin_token, metrics, ready);
  std::unique_ptr<grpc::Server> server = StartGrpcServer(c, service, tokens, metrics);
  // After the gRPC server: the page's uploads go through it, in-process.
  std::unique_ptr<web::WebServer> web_server =
      StartWebServer(c, tokens, store, events, pool, *server, metrics, service);
  pool.Start();
  ready = true;
  LogListening(c, wo.workers, tokens.get());

  const bool restart = WaitForStopSignal(signals, fd_limit, c.drain_s);
  ready = false;
  server->GetHealthCheckService()->Shutdown();  // NOT_SERVING for balancers and probes
  service.StartDraining();
  pool.RequestStop();  // running analyses stop at their next check and go back to QUEUED
  // A dead listener restarts quickly: new connections are refused until it is back.
  const double drain_s = restart ? std::min(c.drain_s, 1.0) : c.drain_s;
  const auto drain = std::chrono::milliseconds(static_cast<int64_t>(drain_s * 1000));
  ShutdownWithin(*server, timer, service, drain);
  web_server.reset();  // its handlers call the pool and the store
  pool.Stop();
  server->Wait();
  timer.Stop();
  admin.reset();
  health_port.reset();
  if (restart) {
    // Calls and connections are gone now; wait (up to a minute) until descriptors are back.
    for (int i = 0; i < 120 && OpenDescriptors() > fd_limit * 3 / 4; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    return kRestartInPlace;
  }
  spdlog::info("stopped cleanly");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  mocapnoise::api::TuneHeapForLargeMessages();
  // Logs go to stderr (README "Operations"); stdout is for what was asked for (--print-config,
  // --help, --version). The logger keeps the default's empty name, so lines look as before.
  spdlog::set_default_logger(std::make_shared<spdlog::logger>(
      "", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
  CLI::App app{
      "mocapnoised: the mocapnoise analysis server (gRPC API mocapnoise.v1).\n"
      "Configuration precedence: defaults < --config file (JSON, keys as below with '_') <\n"
      "environment MOCAPNOISED_<KEY> < flags.  Exit status: 0 clean stop, 2 bad configuration,\n"
      "1 other failure."};
  std::map<std::string, std::string> given;
  std::map<std::string, std::string> flag_values;
  std::string config_file;
  bool print_config = false;
  app.add_option("--config", config_file, "JSON configuration file");
  for (const auto& k : ConfigKeys()) {
    std::string flag = "--" + k.key;
    std::replace(flag.begin(), flag.end(), '_', '-');
    app.add_option(flag, flag_values[k.key], k.help);
  }
  std::string version = "mocapnoised ";
  version += mocapnoise::kVersion;
  app.set_version_flag("--version", version);
  app.add_flag("--print-config", print_config,
               "Print the effective configuration and where each value came from, then exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? mocapnoise::kExitOk : mocapnoise::kExitUsage;
  }
  for (const auto& k : ConfigKeys()) {
    std::string flag = "--" + k.key;
    std::replace(flag.begin(), flag.end(), '_', '-');
    if (app.get_option(flag)->count() > 0) given[k.key] = flag_values[k.key];
  }
  std::map<std::string, std::string> env;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    auto eq = kv.find('=');
    if (kv.rfind("MOCAPNOISED_", 0) == 0 && eq != std::string::npos) {
      env[kv.substr(0, eq)] = kv.substr(eq + 1);
    }
  }
  try {
    ServerConfig c = ResolveConfig(given, config_file, env);
    if (print_config) {
      std::cout << FormatConfig(c);
      return 0;
    }
    if (int rc = Serve(c); rc != kRestartInPlace) return rc;
    spdlog::info("restarting in place");
    execv("/proc/self/exe", argv);
    std::cerr << "mocapnoised: restart failed: " << std::strerror(errno) << "\n";
    return mocapnoise::kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "mocapnoised: " << e.what() << "\n";
    // A configuration the operator must fix (a bad flag, key, token or TLS file) exits with 2,
    // as CLI11's usage errors do, by the mapping the CLI uses too; anything else with 1.
    return mocapnoise::ExitCodeFor(mocapnoise::KindOf(e));
  }
}
