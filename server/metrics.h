#pragma once
// Prometheus metrics of mocapnoised and the admin HTTP port that serves them
// (`--admin-listen ADDR`, off by default): /metrics (text format 0.0.4), /healthz (the process
// answers), /readyz (serving and not draining). With `--admin-token-file`, /metrics needs
// `Authorization: Bearer TOKEN` (admin_token.h).

#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "admin_token.h"

namespace prometheus {
class Registry;
}

namespace mocapnoise::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();

  void JobSubmitted();
  // state: "SUCCEEDED", "FAILED" or "CANCELLED"; seconds of analysis.
  void JobFinished(const std::string& state, double seconds);
  void UploadBytes(uint64_t n);
  void Rpc(const std::string& method, const std::string& code);
  // A call refused before any handler (by the token check), under the same bounded method
  // labels as the interceptor's.
  void Refused(std::string_view path, const std::string& code);

  // A refused web login, mocapnoise_web_login_failures_total{via, reason}: via "login"
  // (POST /login) or "bearer" (an Authorization header); reason "unknown_token", "malformed"
  // (not a JSON {"token"}), "cross_origin" (another site's page) or "throttled" (refused
  // unread during the address's backoff, web_login_throttle.h).
  static constexpr const char* kWebLoginVia[] = {"login", "bearer"};
  static constexpr const char* kWebLoginReasons[] = {"unknown_token", "malformed", "cross_origin",
                                                     "throttled"};
  void WebLoginFailed(std::string_view via, std::string_view reason);

  // Gauges read at each scrape (jobs by state, queue depth, busy workers).
  using GaugeSource = std::function<void(Metrics&)>;
  void SetGaugeSource(GaugeSource source) { gauge_source_ = std::move(source); }
  void SetJobs(const std::string& state, double n);
  void SetQueueDepth(double n);
  void SetWorkersBusy(double n);
  void SetStreamMemory(double bytes);
  void SetStreamCache(double bytes);

  // The checks of a room (room_baseline.h) as gauges the Prometheus rules read:
  // - of the room's latest job (the newest job id checked, not the last to finish: a job queued
  //   earlier that finishes later does not overwrite it): mocapnoise_room_check_verdict{room}
  //   (0 ok, 1 warn, 2 alert), mocapnoise_room_check_alert_t{room} and, per fingerprint value,
  //   mocapnoise_room_check_t, mocapnoise_room_check_ewma_t and mocapnoise_room_fingerprint_mm
  //   {room, kind, estimator, tau}; a room's earlier series are replaced;
  // - of the room's newest alerted check, so an alert outlives the good jobs that follow it:
  //   mocapnoise_room_last_alert_timestamp_seconds{room} and, per value at or over alert_t,
  //   mocapnoise_room_last_alert_t{room, kind, estimator, tau} (max of t and EWMA t);
  // - mocapnoise_room_checks_total{room, verdict}, counted from this process's start.
  // Repeats (RoomCheckGauges::repeat) are neither counted nor taken as the newest alert.
  // Label values stay bounded: only rooms of SetCheckRooms (the rooms of --tokens), or without
  // that the first kMaxCheckRooms rooms, and at most kMaxCheckKeys values a room.
  struct CheckedGauge {
    std::string kind, estimator, tau;
    double value_mm = 0, t = 0, ewma_t = 0;
  };
  struct RoomCheckGauges {
    int64_t job_id = 0;       // orders a room's checks
    double check_time_s = 0;  // Unix seconds
    int verdict = 0;          // 0 ok, 1 warn, 2 alert
    double alert_t = 0;
    std::vector<CheckedGauge> values;
    // A re-analysis of an already checked recording: shown as the room's latest check, but not
    // counted again nor taken as a new alert (the first analysis was).
    bool repeat = false;
  };
  static constexpr size_t kMaxCheckRooms = 64, kMaxCheckKeys = 64;
  void SetCheckRooms(std::set<std::string> rooms);
  // `counted`: false when restoring the gauges from the store at start (no new check).
  void SetRoomCheck(const std::string& room, const RoomCheckGauges& check, bool counted = true);
  // Drops the room's latest-check and newest-alert gauges (not its counters), for a deleted
  // baseline: the caller then sets them again from the room's remaining checks.
  void ClearRoomCheck(const std::string& room);

  std::string Scrape();

  // Counts every RPC by method and status code.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> InterceptorFactory();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  GaugeSource gauge_source_;
};

class AdminServer {
 public:
  // Starts listening on HOST:PORT in a thread; throws mocapnoise::Error when it cannot bind.
  // /metrics answers 401 to a request `token` does not allow.
  AdminServer(const std::string& listen, Metrics& metrics, std::function<bool()> ready,
              AdminToken token = {});
  ~AdminServer();
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace mocapnoise::server
