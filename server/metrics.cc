#include "metrics.h"

#include <httplib.h>
#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "error_status.h"
#include "mocapnoise/api/job_state.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::server {

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  prometheus::Family<prometheus::Counter>& submitted =
      prometheus::BuildCounter()
          .Name("mocapnoise_jobs_submitted_total")
          .Help("Jobs created by uploads and streams")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& finished =
      prometheus::BuildCounter()
          .Name("mocapnoise_jobs_finished_total")
          .Help("Analyses that ended, by final state")
          .Register(*registry);
  prometheus::Family<prometheus::Histogram>& duration =
      prometheus::BuildHistogram()
          .Name("mocapnoise_analysis_duration_seconds")
          .Help("Wall time of one analysis (reading, curves, fit)")
          .Register(*registry);
  prometheus::Histogram& duration_all = duration.Add(
      {}, prometheus::Histogram::BucketBoundaries{0.01, 0.05, 0.1, 0.5, 1, 2, 5, 10, 30, 60, 300});
  prometheus::Family<prometheus::Counter>& upload_bytes =
      prometheus::BuildCounter()
          .Name("mocapnoise_upload_bytes_total")
          .Help("Recording bytes received by UploadRecording")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& web_login_failures =
      prometheus::BuildCounter()
          .Name("mocapnoise_web_login_failures_total")
          .Help("Refused web logins (POST /login, Bearer tokens) by channel and reason")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& rpcs = prometheus::BuildCounter()
                                                      .Name("mocapnoise_rpcs_total")
                                                      .Help("RPCs by method and status code")
                                                      .Register(*registry);
  prometheus::Family<prometheus::Gauge>& jobs =
      prometheus::BuildGauge().Name("mocapnoise_jobs").Help("Jobs by state").Register(*registry);
  prometheus::Gauge& queue_depth = prometheus::BuildGauge()
                                       .Name("mocapnoise_queue_depth")
                                       .Help("Jobs waiting for a worker")
                                       .Register(*registry)
                                       .Add({});
  prometheus::Gauge& workers_busy = prometheus::BuildGauge()
                                        .Name("mocapnoise_workers_busy")
                                        .Help("Workers running an analysis")
                                        .Register(*registry)
                                        .Add({});
  prometheus::Gauge& stream_memory = prometheus::BuildGauge()
                                         .Name("mocapnoise_stream_memory_bytes")
                                         .Help(
                                             "Positions all open streams hold in memory "
                                             "(against --max-streams-mb)")
                                         .Register(*registry)
                                         .Add({});
  prometheus::Gauge& stream_cache = prometheus::BuildGauge()
                                        .Name("mocapnoise_stream_cache_bytes")
                                        .Help(
                                            "Memory of ended streams kept for the next one "
                                            "(--stream-cache-mb, --stream-cache-idle-s)")
                                        .Register(*registry)
                                        .Add({});
  prometheus::Family<prometheus::Gauge>& check_verdict =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_check_verdict")
          .Help("Verdict of the room's latest checked job: 0 ok, 1 warn, 2 alert")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& check_alert_t =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_check_alert_t")
          .Help("Critical t above which the room's latest check alerts")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& check_t =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_check_t")
          .Help("Latest check's t of a fingerprint value (this session against the baseline)")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& check_ewma_t =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_check_ewma_t")
          .Help("Latest check's EWMA t of a fingerprint value (sessions since the baseline)")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& fingerprint_mm =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_fingerprint_mm")
          .Help("Latest checked fingerprint value (ADEV at a nominal tau), mm")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& last_alert_time =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_last_alert_timestamp_seconds")
          .Help("Unix time of the room's newest check judged alert")
          .Register(*registry);
  prometheus::Family<prometheus::Gauge>& last_alert_t =
      prometheus::BuildGauge()
          .Name("mocapnoise_room_last_alert_t")
          .Help("Newest alerted check's max(t, EWMA t) of each value at or over alert_t")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& checks =
      prometheus::BuildCounter()
          .Name("mocapnoise_room_checks_total")
          .Help("Jobs checked against the room's baseline since the server started, by verdict")
          .Register(*registry);
  std::mutex check_mu;
  std::optional<std::set<std::string>> check_rooms;  // unset: the first kMaxCheckRooms seen
  std::set<std::string> rooms_seen;
  // Rooms left out of the gauges (development mode, beyond kMaxCheckRooms), each logged once.
  std::set<std::string> rooms_left_out;
  // Per room, the series of its fingerprint values now exported (to remove when replaced).
  std::map<std::string, std::vector<prometheus::Labels>> room_series, alert_series;
  std::map<std::string, int64_t> latest_job;   // per room, the job the latest gauges show
  std::map<std::string, double> alert_time_s;  // per room, the newest alert's time
  std::mutex scrape_mu;

  void CountFromZero(const std::string& room);  // under check_mu
};

Metrics::Metrics() : impl_(std::make_unique<Impl>()) {
  impl_->submitted.Add({});
  impl_->upload_bytes.Add({});
  for (v1::JobState s : api::JobStates()) {
    if (api::IsFinal(s)) impl_->finished.Add({{"state", api::JobStateName(s)}});
  }
  // Every series from the start at 0, so that a rate() sees the first failure.
  for (const char* via : kWebLoginVia) {
    for (const char* reason : kWebLoginReasons) {
      impl_->web_login_failures.Add({{"via", via}, {"reason", reason}});
    }
  }
}
Metrics::~Metrics() = default;

void Metrics::WebLoginFailed(std::string_view via, std::string_view reason) {
  // Only the fixed label values: anything else is a bug here, counted as the closest fit.
  auto known = [](std::string_view v, const auto& set) {
    return std::find(std::begin(set), std::end(set), v) != std::end(set);
  };
  const std::string v(known(via, kWebLoginVia) ? via : "login");
  const std::string r(known(reason, kWebLoginReasons) ? reason : "malformed");
  impl_->web_login_failures.Add({{"via", v}, {"reason", r}}).Increment();
}

void Metrics::JobSubmitted() { impl_->submitted.Add({}).Increment(); }
void Metrics::JobFinished(const std::string& state, double seconds) {
  impl_->finished.Add({{"state", state}}).Increment();
  impl_->duration_all.Observe(seconds);
}
void Metrics::UploadBytes(uint64_t n) {
  impl_->upload_bytes.Add({}).Increment(static_cast<double>(n));
}
void Metrics::Rpc(const std::string& method, const std::string& code) {
  impl_->rpcs.Add({{"method", method}, {"code", code}}).Increment();
}
void Metrics::SetJobs(const std::string& state, double n) {
  impl_->jobs.Add({{"state", state}}).Set(n);
}
void Metrics::SetQueueDepth(double n) { impl_->queue_depth.Set(n); }
void Metrics::SetWorkersBusy(double n) { impl_->workers_busy.Set(n); }
void Metrics::SetStreamMemory(double bytes) { impl_->stream_memory.Set(bytes); }
void Metrics::SetStreamCache(double bytes) { impl_->stream_cache.Set(bytes); }

namespace {
constexpr const char* kVerdictNames[] = {"ok", "warn", "alert"};
}  // namespace

// A counter's series from 0: Prometheus' increase() cannot see the first check of a series
// that appears already at 1.
void Metrics::Impl::CountFromZero(const std::string& room) {
  if (!rooms_seen.insert(room).second) return;
  for (const char* verdict : kVerdictNames) checks.Add({{"room", room}, {"verdict", verdict}});
}

void Metrics::SetCheckRooms(std::set<std::string> rooms) {
  std::lock_guard lock(impl_->check_mu);
  for (const std::string& room : rooms) impl_->CountFromZero(room);
  impl_->check_rooms = std::move(rooms);
}

namespace {

prometheus::Labels ValueLabels(const std::string& room, const Metrics::CheckedGauge& v) {
  return {{"room", room}, {"kind", v.kind}, {"estimator", v.estimator}, {"tau", v.tau}};
}

template <typename... Family>
void RemoveSeries(std::vector<prometheus::Labels>& series, Family&... families) {
  for (const prometheus::Labels& old : series) (families.Remove(&families.Add(old)), ...);
  series.clear();
}

}  // namespace

void Metrics::SetRoomCheck(const std::string& room, const RoomCheckGauges& check, bool counted) {
  Impl& m = *impl_;
  std::lock_guard lock(m.check_mu);
  if (m.check_rooms ? !m.check_rooms->count(room)
                    : !m.rooms_seen.count(room) && m.rooms_seen.size() >= kMaxCheckRooms) {
    // Said once per room (and the set bounded as the labels are), not dropped in silence.
    constexpr size_t kMaxLogged = 1000;
    if (m.rooms_left_out.size() < kMaxLogged && m.rooms_left_out.insert(room).second) {
      if (m.check_rooms) {
        spdlog::warn(
            "/metrics: room {} has no room-check gauges: it is none of the rooms of "
            "--tokens",
            report::Escaped(room));
      } else {
        spdlog::warn(
            "/metrics: room {} has no room-check gauges: without --tokens only the first "
            "{} rooms checked get them (label values stay bounded; --tokens names the "
            "rooms); {} rooms left out so far",
            report::Escaped(room), kMaxCheckRooms, m.rooms_left_out.size());
      }
      if (m.rooms_left_out.size() == kMaxLogged) {
        spdlog::warn(
            "/metrics: {} rooms left out of the room-check gauges; further ones are not "
            "logged",
            kMaxLogged);
      }
    }
    return;
  }
  if (check.verdict < 0 || check.verdict > 2) return;
  m.CountFromZero(room);
  if (counted && !check.repeat)
    m.checks.Add({{"room", room}, {"verdict", kVerdictNames[check.verdict]}}).Increment();

  auto latest = m.latest_job.find(room);
  if (latest == m.latest_job.end() || check.job_id >= latest->second) {
    m.latest_job[room] = check.job_id;
    m.check_verdict.Add({{"room", room}}).Set(check.verdict);
    m.check_alert_t.Add({{"room", room}}).Set(check.alert_t);
    std::vector<prometheus::Labels>& series = m.room_series[room];
    RemoveSeries(series, m.check_t, m.check_ewma_t, m.fingerprint_mm);
    for (const CheckedGauge& v : check.values) {
      if (series.size() == kMaxCheckKeys) break;
      series.push_back(ValueLabels(room, v));
      m.check_t.Add(series.back()).Set(v.t);
      m.check_ewma_t.Add(series.back()).Set(v.ewma_t);
      m.fingerprint_mm.Add(series.back()).Set(v.value_mm);
    }
  }

  auto alerted = m.alert_time_s.find(room);
  if (check.verdict == 2 && !check.repeat &&
      (alerted == m.alert_time_s.end() || check.check_time_s >= alerted->second)) {
    m.alert_time_s[room] = check.check_time_s;
    m.last_alert_time.Add({{"room", room}}).Set(check.check_time_s);
    std::vector<prometheus::Labels>& series = m.alert_series[room];
    RemoveSeries(series, m.last_alert_t);
    for (const CheckedGauge& v : check.values) {
      const double t = std::max(v.t, v.ewma_t);
      if (!(t >= check.alert_t)) continue;
      if (series.size() == kMaxCheckKeys) break;
      series.push_back(ValueLabels(room, v));
      m.last_alert_t.Add(series.back()).Set(t);
    }
  }
}

void Metrics::ClearRoomCheck(const std::string& room) {
  Impl& m = *impl_;
  std::lock_guard lock(m.check_mu);
  if (m.latest_job.erase(room) > 0) {
    m.check_verdict.Remove(&m.check_verdict.Add({{"room", room}}));
    m.check_alert_t.Remove(&m.check_alert_t.Add({{"room", room}}));
  }
  RemoveSeries(m.room_series[room], m.check_t, m.check_ewma_t, m.fingerprint_mm);
  if (m.alert_time_s.erase(room) > 0) {
    m.last_alert_time.Remove(&m.last_alert_time.Add({{"room", room}}));
  }
  RemoveSeries(m.alert_series[room], m.last_alert_t);
}

std::string Metrics::Scrape() {
  std::lock_guard lock(impl_->scrape_mu);
  if (gauge_source_) gauge_source_(*this);
  return prometheus::TextSerializer().Serialize(impl_->registry->Collect());
}

namespace {

// A label from a fixed set: a client can call any path, and each distinct label would be a
// new series kept for the life of the process.
std::string MethodLabel(std::string_view path) {
  static const std::set<std::string, std::less<>> kOurs = {
      "UploadRecording", "GetUpload",      "StreamSamples", "GetJob",        "ListJobs",
      "WatchJob",        "WaitJob",        "CancelJob",     "GetResult",     "GetServerStatus",
      "CompareJobs",     "CreateBaseline", "GetBaseline",   "ListBaselines", "DeleteBaseline"};
  // "/mocapnoise.v1.NoiseAnalysisService/GetJob" -> "GetJob"
  constexpr std::string_view kService = "/mocapnoise.v1.NoiseAnalysisService/";
  if (path.starts_with(kService)) {
    auto it = kOurs.find(path.substr(kService.size()));
    if (it != kOurs.end()) return *it;
  }
  for (std::string_view known : {"/grpc.health.v1.Health/Check", "/grpc.health.v1.Health/Watch",
                                 "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                 "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo"}) {
    if (path == known) return std::string(known);
  }
  return "other";
}

class CountingInterceptor final : public grpc::experimental::Interceptor {
 public:
  CountingInterceptor(Metrics& m, std::string method) : m_(m), method_(std::move(method)) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_STATUS)) {
      m_.Rpc(method_, StatusCodeName(methods->GetSendStatus().error_code()));
    }
    methods->Proceed();
  }

 private:
  Metrics& m_;
  std::string method_;
};

class CountingFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit CountingFactory(Metrics& m) : m_(m) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new CountingInterceptor(m_, MethodLabel(info->method() ? info->method() : ""));
  }

 private:
  Metrics& m_;
};

}  // namespace

void Metrics::Refused(std::string_view path, const std::string& code) {
  Rpc(MethodLabel(path), code);
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
Metrics::InterceptorFactory() {
  return std::make_unique<CountingFactory>(*this);
}

struct AdminServer::Impl {
  httplib::Server http;
};

AdminServer::AdminServer(const std::string& listen, Metrics& metrics, std::function<bool()> ready,
                         AdminToken token)
    : impl_(std::make_unique<Impl>()) {
  auto colon = listen.rfind(':');
  if (colon == std::string::npos) throw ConfigError("admin_listen: expected HOST:PORT");
  std::string host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
  int port = std::atoi(listen.c_str() + colon + 1);
  auto& http = impl_->http;
  http.Get("/metrics", [&metrics, token = std::move(token)](const httplib::Request& req,
                                                            httplib::Response& res) {
    if (!token.Allows(req.get_header_value("Authorization"))) {
      // RFC 6750 section 3: the challenge names the scheme the client is to use.
      res.status = 401;
      res.set_header("WWW-Authenticate", "Bearer realm=\"mocapnoised admin\"");
      res.set_content(
          "/metrics needs Authorization: Bearer TOKEN, the token of the server's "
          "--admin-token-file\n",
          "text/plain");
      return;
    }
    res.set_content(metrics.Scrape(), "text/plain; version=0.0.4; charset=utf-8");
  });
  http.Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    res.set_content("ok\n", "text/plain");
  });
  http.Get("/readyz", [ready = std::move(ready)](const httplib::Request&, httplib::Response& res) {
    bool ok = ready();
    res.status = ok ? 200 : 503;
    res.set_content(ok ? "ready\n" : "not ready (starting or draining)\n", "text/plain");
  });
  if (port == 0) {
    port_ = http.bind_to_any_port(host.c_str());
  } else {
    port_ = http.bind_to_port(host.c_str(), port) ? port : -1;
  }
  if (port_ <= 0) throw Error("cannot listen on " + listen + " (admin port)");
  thread_ = std::thread([this] { impl_->http.listen_after_bind(); });
}

AdminServer::~AdminServer() {
  impl_->http.stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace mocapnoise::server
