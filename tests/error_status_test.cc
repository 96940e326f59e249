// The server's one mapping of failures to gRPC status codes (server/error_status.h), as the
// handlers answer them and the worker stores them as a job's error code.

#include "error_status.h"

#include <gtest/gtest.h>

#include <new>
#include <stdexcept>

#include "store/job_store.h"

namespace mocapnoise::server {
namespace {

grpc::StatusCode CodeFor(const std::exception& e) { return StatusFor(e).error_code(); }

TEST(StatusFor, EachKindGetsItsCode) {
  EXPECT_EQ(CodeFor(InputError("f", FilePosition::None(), "x", "y")),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(CodeFor(SpecError("--taus: bad")), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(CodeFor(Cancelled()), grpc::StatusCode::CANCELLED);
  EXPECT_EQ(CodeFor(OverLimit("too big")), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(CodeFor(std::bad_alloc()), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(CodeFor(StoreError("database or disk is full")), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(CodeFor(StoreError("connection refused")), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(CodeFor(ConfigError("workers: bad")), grpc::StatusCode::INTERNAL);
  EXPECT_EQ(CodeFor(std::runtime_error("bug")), grpc::StatusCode::INTERNAL);
}

TEST(StatusFor, MessagesAreWhatOrSayOutOfMemory) {
  EXPECT_EQ(StatusFor(SpecError("--fit must be auto")).error_message(), "--fit must be auto");
  EXPECT_EQ(StatusFor(std::bad_alloc()).error_message(), "the analysis ran out of memory");
}

TEST(StatusFor, JobErrorCodesAreTheCodeNames) {
  EXPECT_STREQ(StatusCodeName(CodeFor(SpecError("s"))), "INVALID_ARGUMENT");
  EXPECT_STREQ(StatusCodeName(CodeFor(OverLimit("o"))), "RESOURCE_EXHAUSTED");
  EXPECT_STREQ(StatusCodeName(CodeFor(std::runtime_error("r"))), "INTERNAL");
  EXPECT_STREQ(StatusCodeName(static_cast<grpc::StatusCode>(99)), "UNKNOWN");
}

}  // namespace
}  // namespace mocapnoise::server
