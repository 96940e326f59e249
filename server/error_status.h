#pragma once
// The one mapping of the server's failures to gRPC status codes, used by the unary handlers
// (service.cc) and, as a job's error code, by the worker (jobs.cc).

#include <grpcpp/grpcpp.h>

#include <exception>

#include "mocapnoise/api/status_code.h"
#include "mocapnoise/error.h"

namespace mocapnoise::server {

// A bound of the server (memory, result size, disk) a job cannot stay within: not the
// caller's mistake, but the same request fails again on this server.
class OverLimit : public Error {
 public:
  using Error::Error;
};

// Store failures become codes a client can act on: a full disk is RESOURCE_EXHAUSTED, anything
// else (a PostgreSQL blip, a locked file) UNAVAILABLE; neither is the caller's fault.
grpc::Status StoreStatus(const std::exception& e);

// Bad input and invalid specs are INVALID_ARGUMENT, server bounds and out-of-memory
// RESOURCE_EXHAUSTED, store failures as StoreStatus, a cancelled analysis CANCELLED; anything
// else (a bug, a configuration error escaping a handler) INTERNAL. The message is what() but
// for out-of-memory, whose what() says nothing.
grpc::Status StatusFor(const std::exception& e);

using api::StatusCodeName;  // job error codes, metric labels

}  // namespace mocapnoise::server
