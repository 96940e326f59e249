#pragma once
// The analysis words of `mocapnoise analyze` (report::SpecArgs) as the v1 AnalysisSpec message
// and back, so a remote job is built from the same words as a local run.

#include <optional>

#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/v1/noise_analysis_service.pb.h"

namespace mocapnoise::api {

// Checks the words first (report::BuildSpec throws SpecError naming the flag), so
// a usage mistake is reported before anything is sent.
v1::AnalysisSpec SpecToProto(const report::SpecArgs& args, std::optional<double> rate_hz);

// Empty message fields take the SpecArgs defaults.
report::SpecArgs SpecArgsFromProto(const v1::AnalysisSpec& spec);

}  // namespace mocapnoise::api
