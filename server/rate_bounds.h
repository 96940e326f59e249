#pragma once
// The lowest sampling rate a recording or stream may declare (the highest is --max-rate-hz).
// Below it a rate is a mistake, not a slow recording: 1e-300 Hz would make the best averaging
// time 1e300 s. One sample every 1000 s still covers a long drift study of a fixed rig.

#include <cstdio>
#include <string>

namespace mocapnoise::server {

constexpr double kMinRateHz = 1e-3;

// A rate in messages: "0.001", "100000", "1e-300" (not to_string's "0.000000").
inline std::string RateText(double hz) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", hz);
  return buf;
}

}  // namespace mocapnoise::server
