#pragma once
// A job's check against its room's baseline (v1.RoomCheck) as the JSON that `result --json`
// puts under "room_check": one conversion for the CLI and the web interface's downloads.

#include <nlohmann/json.hpp>

#include "mocapnoise/v1/noise_analysis_service.pb.h"

namespace mocapnoise::api {

bool HasCheck(const v1::RoomCheck& c);

// {"verdict", "reason", "baseline", "alert_t", "warn_t", "check_time", "values": [{"key",
// "value_mm", "ratio", "t", "ewma_t", "verdict", "tau_s", "kind", "estimator",
// "baseline_geomean_mm", "band_low_mm", "band_high_mm"}], "recording_sha256", "repeat_of" (null
// or "jobs/N"), "notes"}.
nlohmann::json CheckJson(const v1::RoomCheck& c);

}  // namespace mocapnoise::api
