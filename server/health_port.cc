#include "health_port.h"

#include <grpcpp/grpcpp.h>

#include "grpc/health/v1/health.grpc.pb.h"
#include "mocapnoise/error.h"
#include "without_reflection.h"

namespace mocapnoise::server {

namespace hv1 = grpc::health::v1;

class HealthPort::Service final : public hv1::Health::CallbackService {
 public:
  explicit Service(std::function<bool(const std::string&)> ready) : ready_(std::move(ready)) {}
  grpc::ServerUnaryReactor* Check(grpc::CallbackServerContext* ctx,
                                  const hv1::HealthCheckRequest* req,
                                  hv1::HealthCheckResponse* resp) override {
    auto* r = ctx->DefaultReactor();
    if (req->service() != "" && req->service() != "mocapnoise.v1.NoiseAnalysisService") {
      r->Finish({grpc::StatusCode::NOT_FOUND, "unknown service " + req->service()});
      return r;
    }
    resp->set_status(ready_(req->service()) ? hv1::HealthCheckResponse::SERVING
                                            : hv1::HealthCheckResponse::NOT_SERVING);
    r->Finish(grpc::Status::OK);
    return r;
  }

 private:
  std::function<bool(const std::string&)> ready_;
};

HealthPort::HealthPort(const std::string& listen, std::function<bool(const std::string&)> ready)
    : service_(std::make_unique<Service>(std::move(ready))) {
  grpc::ServerBuilder b;
  b.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port_);
  b.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);  // a port in use is an error
  b.RegisterService(service_.get());
  b.SetOption(WithoutReflection());  // a plaintext port for probes: health and nothing else
  server_ = b.BuildAndStart();
  if (!server_ || port_ == 0) throw Error("cannot listen on " + listen + " (health)");
}

HealthPort::~HealthPort() {
  if (server_) server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

}  // namespace mocapnoise::server
