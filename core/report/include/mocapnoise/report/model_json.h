#pragma once
// JSON for noise models and fits, in the field names of the analysis schema, so a fit's output
// can be fed back to `mocapnoise simulate --model`.

#include <nlohmann/json.hpp>
#include <string>

#include "mocapnoise/analysis.h"
#include "mocapnoise/fit.h"
#include "mocapnoise/model.h"

namespace mocapnoise::report {

nlohmann::json ModelToJson(const NoiseModel& model);

// Reads {"h_0":..., "gauss_markov":[{"qc":..,"tc_s":..}], ...}, the "fit" object of a channel,
// or a whole analysis JSON (its first fitted channel). Throws SpecError (the model is the
// caller's choice: `simulate --model`, exit status 2) naming the field that is missing or not
// a number; unknown fields are an error too.
NoiseModel ModelFromJson(const nlohmann::json& j);

nlohmann::json FitToJson(const ChannelResult& channel, const FitResult& fit, double tau0_s);

}  // namespace mocapnoise::report
