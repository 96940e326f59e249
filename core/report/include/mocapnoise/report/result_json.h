#pragma once
// The `mocapnoise.analysis/1` JSON document (README "JSON output"), written by
// `mocapnoise analyze --json` and stored by the server as the result of a job.

#include <nlohmann/json.hpp>

#include "mocapnoise/analysis.h"

namespace mocapnoise::report {

nlohmann::json AnalysisToJson(const AnalysisResult& result);

// The document's "static_check" object.
nlohmann::json StaticCheckToJson(const StaticCheck& check);

}  // namespace mocapnoise::report
