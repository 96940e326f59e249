#pragma once
// Prometheus metrics of mocapnoised and the admin HTTP port that serves them
// (`--admin-listen ADDR`, off by default): /metrics (text format 0.0.4), /healthz (the process
// answers), /readyz (serving and not draining).

#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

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

  // Gauges read at each scrape (jobs by state, queue depth, busy workers).
  using GaugeSource = std::function<void(Metrics&)>;
  void SetGaugeSource(GaugeSource source) { gauge_source_ = std::move(source); }
  void SetJobs(const std::string& state, double n);
  void SetQueueDepth(double n);
  void SetWorkersBusy(double n);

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
  AdminServer(const std::string& listen, Metrics& metrics, std::function<bool()> ready);
  ~AdminServer();
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace mocapnoise::server
