#include "mocapnoise/api/timestamp.h"

#include <chrono>
#include <cstdio>
#include <ctime>

namespace mocapnoise::api {

google::protobuf::Timestamp TimestampFromUnixMs(int64_t unix_ms) {
  google::protobuf::Timestamp t;
  t.set_seconds(unix_ms / 1000);
  t.set_nanos(static_cast<int32_t>(unix_ms % 1000) * 1000000);
  return t;
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string IsoUtc(const google::protobuf::Timestamp& t) {
  if (t.seconds() == 0 && t.nanos() == 0) return "";
  std::time_t s = t.seconds();
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];  // room for any int fields (the compiler checks the worst case)
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, t.nanos() / 1000000);
  return buf;
}

}  // namespace mocapnoise::api
