#pragma once
// How the remote commands show a job's check against its room's baseline (Job.check).

#include <nlohmann/json.hpp>
#include <ostream>

#include "mocapnoise/api/check_json.h"
#include "mocapnoise/v1/noise_analysis_service.pb.h"

namespace mocapnoise::cli {

using api::CheckJson;  // mocapnoise/api/check_json.h
using api::HasCheck;

// "check against baseline B: alert: REASON", then one line per value.
void PrintCheck(const v1::RoomCheck& c, std::ostream& out);

}  // namespace mocapnoise::cli
