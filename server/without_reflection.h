#pragma once
// gRPC's reflection plugin, once registered, is added to every server the process builds
// (the health-only port too, where it would reveal the whole API without a token). This
// builder option takes it off a server.

#include <grpcpp/impl/server_builder_option.h>

#include <memory>

namespace mocapnoise::server {

std::unique_ptr<grpc::ServerBuilderOption> WithoutReflection();

}  // namespace mocapnoise::server
