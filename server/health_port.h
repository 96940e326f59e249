#pragma once
// A plaintext port that serves only grpc.health.v1 (`--health-listen ADDR`), for probes that
// cannot speak TLS (Kubernetes' native gRPC probes). It reveals nothing but SERVING /
// NOT_SERVING, so it may listen beyond loopback while the API itself requires TLS there.

#include <functional>
#include <memory>
#include <string>

namespace grpc {
class Server;
}

namespace mocapnoise::server {

class HealthPort {
 public:
  // ready(service) -> serving? for "" (the process) and "mocapnoise.v1.NoiseAnalysisService".
  HealthPort(const std::string& listen, std::function<bool(const std::string&)> ready);
  ~HealthPort();
  int port() const { return port_; }

 private:
  class Service;
  std::unique_ptr<Service> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

}  // namespace mocapnoise::server
