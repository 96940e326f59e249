#pragma once
// A panel's legend, in the right margin beside the plot area (never over a curve): one
// swatch and one or two lines of text (class 'legend') per entry.

#include <ostream>
#include <string>
#include <vector>

#include "plot/plot_axes.h"

namespace mocapnoise::cli::plot {

struct LegendEntry {
  enum class Kind { kMeasured, kBand, kComponent, kTotal, kSlopes };
  Kind kind = Kind::kMeasured;
  std::string color;
  std::string title;
  std::string detail;  // a smaller second line, may be empty
};

// Entries top to bottom, then `note` (e.g. the fit's method and outcome) in grey below them.
void DrawLegend(std::ostream& svg, const Axes& a, const std::vector<LegendEntry>& entries,
                const std::string& note);

}  // namespace mocapnoise::cli::plot
