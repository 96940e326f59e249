#pragma once
// The `mocapnoise.noise_map/1` JSON document (README "Noise across the volume"), written by
// `mocapnoise noisemap --json`.

#include <nlohmann/json.hpp>
#include <string>

#include "mocapnoise/noise_map.h"

namespace mocapnoise::report {

nlohmann::json NoiseMapToJson(const NoiseMap& map);

// A spread in words for the table, FIGURE naming what is spread ("h_-2", "adev"):
// "x4.3, worst P8"; "0 at P2, worst P8" when some place has 0 (no ratio); "no worst place:
// every h_-2 is 0" when every place has 0 (as the JSON's null worst).
std::string SpreadWords(const NoiseMapSpread& s, const NoiseMap& map, const std::string& figure);

}  // namespace mocapnoise::report
