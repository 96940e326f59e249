#pragma once
// The fitted noise model in physical form: what a lab engineer reads off a coefficient
// (docs/method.md §9, where each conversion is derived), for the JSON `fit.physical` object and
// the table.

#include <nlohmann/json.hpp>

#include "mocapnoise/model.h"

namespace mocapnoise::report {

// {"white_rms_per_frame", "random_walk_k", "flicker_floor", "drift_rate",
//  "gauss_markov":[{"sigma","tc_s"}], "sinusoids":[{"amplitude","rms","f0_hz","period_s"}]}
// in the channel's unit (and unit/√s, unit/s); absent terms are 0. tau0_s is the sample
// interval.
nlohmann::json PhysicalJson(const NoiseModel& m, double tau0_s);

}  // namespace mocapnoise::report
