#pragma once
// The human-readable table and the CSV of an analysis, written from its JSON
// (mocapnoise.analysis/1), so that `analyze` and the remote `submit --wait` / `result` print
// the same thing for the same result.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>

#include "mocapnoise/report/analysis_csv.h"

namespace mocapnoise::cli {

// Input summary, warnings, then per channel its curves (m, tau_s, dev, bounds, terms, EDF, α),
// fit and PSD lines; the pair statistics last. Missing bounds print as "-".
void WriteAnalysisTable(const nlohmann::json& analysis, std::ostream& out);

// The CSV: one writer for the CLI and the web interface (mocapnoise/report/analysis_csv.h).
using report::CsvField;
using report::WriteAnalysisCsv;

}  // namespace mocapnoise::cli
