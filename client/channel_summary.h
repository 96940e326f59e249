#pragma once
// The plain-language line that opens a channel in the table: the noise per frame, drift or
// random walk, and the best averaging time, in the channel's unit.

#include <nlohmann/json.hpp>
#include <string>

namespace mocapnoise::cli {

// "white noise 0.0201 mm RMS per frame at 120 Hz; random walk 3.1e-05 mm/√s; best averaging
// time 4.27 s at 0.00263 mm" from one channel of the analysis JSON (with its fit when there
// is one: docs/method.md §9) and the recording's rate.
std::string ChannelSummary(const nlohmann::json& channel, double rate_hz);

}  // namespace mocapnoise::cli
