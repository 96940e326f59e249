#include "error_status.h"

#include <string>

#include "store/job_store.h"

namespace mocapnoise::server {

grpc::Status StoreStatus(const std::exception& e) {
  const std::string what = e.what();
  if (IsDiskFull(e)) {
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "the server's disk is full; retry once space is freed (reads still work)"};
  }
  return {grpc::StatusCode::UNAVAILABLE, "the job store is unavailable (" + what + "); retry"};
}

grpc::Status StatusFor(const std::exception& e) {
  // Server-side types first: both are kOther to the core's classification.
  if (dynamic_cast<const OverLimit*>(&e)) return {grpc::StatusCode::RESOURCE_EXHAUSTED, e.what()};
  if (dynamic_cast<const StoreError*>(&e)) return StoreStatus(e);
  switch (KindOf(e)) {
    case ErrorKind::kInput:
    case ErrorKind::kSpec:
      return {grpc::StatusCode::INVALID_ARGUMENT, e.what()};
    case ErrorKind::kCancelled:
      return {grpc::StatusCode::CANCELLED, e.what()};
    case ErrorKind::kOutOfMemory:
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the analysis ran out of memory"};
    case ErrorKind::kConfig:
    case ErrorKind::kOther:
      break;
  }
  return {grpc::StatusCode::INTERNAL, e.what()};
}

}  // namespace mocapnoise::server
