#pragma once
// WebServer: mocapnoised's web interface (--web-listen HOST:PORT, off by default) on its own
// HTTP listener, HTTPS with the gRPC port's certificate flags. It serves the embedded pages
// (web_assets.h), the login (web_auth.h) and the JSON endpoints (web_jobs_api.h); its
// handlers only parse the request, ask those, and write the reply.

#include <grpcpp/channel.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "auth.h"
#include "jobs.h"
#include "metrics.h"
#include "store/job_store.h"

namespace mocapnoise::server::web {

struct WebOptions {
  std::string listen;                            // HOST:PORT (port 0: any free port)
  std::string tls_cert, tls_key, tls_client_ca;  // PEM files; empty cert: plain HTTP
  std::shared_ptr<const TokenTable> tokens;      // null: auth off (loopback development)
  std::chrono::seconds session_ttl{std::chrono::hours(12)};
  // The gRPC service, in-process, that uploads go through (null: uploads are refused).
  std::shared_ptr<grpc::Channel> service;
  uint64_t max_upload_bytes = uint64_t{2} << 30;  // larger bodies: 413 before any byte is read
  Metrics* metrics = nullptr;                     // counts refused logins (null: not counted)
  // A RECEIVING stream's frames so far, as GetJob reports them (null: the stored count, 0).
  std::function<std::optional<uint64_t>(int64_t job_id)> live_frames;
};

class WebServer {
 public:
  // Binds and starts serving in a thread; throws mocapnoise::Error when it cannot bind or
  // read the certificate.
  WebServer(const WebOptions& options, JobStore& store, JobEvents& events, WorkerPool& pool);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::thread thread_;
};

}  // namespace mocapnoise::server::web
