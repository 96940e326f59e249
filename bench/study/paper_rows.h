#pragma once
// The 'All' rows of the paper's Tables A1-A3 (T40, Bonita, Vantage; sub-tables a-g: x1, y1, z1,
// x2, y2, z2, distance), as printed, and their cleaning (docs/method.md §1.5 item 12): terms that
// are numerical zeros dropped, GM terms printed with the same T_c merged, and rows whose
// remaining terms leave the physical bounds or the fitter's T_c spacing rejected with a reason.

#include <cstdint>
#include <string>
#include <vector>

#include "mocapnoise/model.h"

namespace mocapnoise::study {

struct PaperRow {
  std::string name;  // e.g. "A1b T40 y1 All"
  NoiseModel printed;
};

// Every 'All' row as printed (OCR artefacts resolved as docs/method.md §1.5 says; where two
// table rows are merged on one line, the first value of each pair).
std::vector<PaperRow> PaperAllRows();

struct CleanedRow {
  std::string name;
  NoiseModel model;
  bool valid = false;
  std::string reason;  // why the row is not physically valid (when !valid)
};

// Cleaning for a record of `samples` samples at `rate_hz`, fitted up to tau = samples / 4:
// - drop every term whose AVAR never reaches kNegligibleShare of the total on the octave grid;
// - merge GM terms whose T_c agree within 1 % (q_c^2 add);
// - reject the row when a remaining T_c lies outside [max(2 tau0, tau_1 / 2), tau_max / 2],
//   two T_c are closer than the factor 3 the fitter separates, q_c or A exceeds 1 (the paper's
//   bounds), or f0 lies outside [2 / T, 0.371 / tau0] (the AVAR bump would be invisible).
CleanedRow CleanRow(const PaperRow& row, int64_t samples, double rate_hz);

// The share below which a printed term counts as a numerical zero (1e-157, q_c = 6e-12 ...).
constexpr double kNegligibleShare = 1e-3;

}  // namespace mocapnoise::study
