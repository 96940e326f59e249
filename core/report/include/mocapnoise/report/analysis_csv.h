#pragma once
// The CSV of an analysis, written from its JSON (mocapnoise.analysis/1): one writer for
// `analyze --csv`, `result --csv` and the web interface's CSV download, so all three are the
// same bytes for the same result (README "--csv").

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>

namespace mocapnoise::report {

// One row per curve point: channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit (empty
// cells where a bound or the EDF does not exist; dev, lo, hi in the unit column's unit,
// DeviationUnit: the channel's, unit·s for TDEV of frequency-type data). With a fit, a
// blank line, "# fit" and rows channel,parameter,value,unit,ci95_lo,ci95_hi; with a PSD, a blank
// line, "# psd" and rows channel,kind(line|spectrum),f_hz,value,unit (analysis_csv.cc). Channel
// names and units are CsvField-quoted.
void WriteAnalysisCsv(const nlohmann::json& analysis, std::ostream& out);

// Unit of the deviation `estimator` of data in `unit`: frequency-type data (positions) give
// deviations in the unit and TDEV in unit·s (TDEV = tau MDEV / sqrt(3), IEEE Std 1139-2008
// §3.2); phase-type data give unit/s and TDEV in the unit.
std::string DeviationUnit(const std::string& unit, const std::string& data_type,
                          const std::string& estimator);

// `text` as one RFC 4180 field: as it is, or in double quotes (inner quotes doubled) when it
// holds a comma, a double quote, CR or LF.
std::string CsvField(std::string_view text);

}  // namespace mocapnoise::report
