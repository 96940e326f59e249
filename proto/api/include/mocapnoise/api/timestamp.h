#pragma once
// google.protobuf.Timestamp from the store's Unix milliseconds, and as ISO 8601 text.

#include <cstdint>
#include <string>

#include "google/protobuf/timestamp.pb.h"

namespace mocapnoise::api {

google::protobuf::Timestamp TimestampFromUnixMs(int64_t unix_ms);

// The wall clock now, in the store's Unix milliseconds.
int64_t NowUnixMs();

// "2024-05-01T12:00:00.250Z" (UTC, milliseconds); "" for the unset (zero) timestamp.
std::string IsoUtc(const google::protobuf::Timestamp& t);

}  // namespace mocapnoise::api
