#pragma once
// The human-readable table and the CSV of an analysis, written from its JSON
// (mocapnoise.analysis/1), so that `analyze` and the remote `submit --wait` / `result` print
// the same thing for the same result.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>

namespace mocapnoise::cli {

// Input summary, warnings, then per channel its curves (m, tau_s, dev, bounds, terms, EDF, α),
// fit and PSD lines; the pair statistics last. Missing bounds print as "-".
void WriteAnalysisTable(const nlohmann::json& analysis, std::ostream& out);

// One row per curve point: channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit (empty
// cells where a bound or the EDF does not exist; dev, lo, hi in the channel's unit). With a fit, a
// blank line, "# fit" and rows channel,parameter,value,unit,ci95_lo,ci95_hi; with a PSD, a blank
// line, "# psd" and rows channel,kind(line|spectrum),f_hz,value,unit (analysis_csv.cc). Channel
// names and units are CsvField-quoted.
void WriteAnalysisCsv(const nlohmann::json& analysis, std::ostream& out);

// `text` as one RFC 4180 field: as it is, or in double quotes (inner quotes doubled) when it
// holds a comma, a double quote, CR or LF.
std::string CsvField(std::string_view text);

}  // namespace mocapnoise::cli
