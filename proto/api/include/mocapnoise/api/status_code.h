#pragma once
// gRPC status codes by their names ("INVALID_ARGUMENT"), as the server's metrics and job
// errors and the CLI's messages show them.

#include <grpcpp/support/status_code_enum.h>

namespace mocapnoise::api {

// "UNKNOWN" for a value outside the enum.
const char* StatusCodeName(grpc::StatusCode code);

}  // namespace mocapnoise::api
