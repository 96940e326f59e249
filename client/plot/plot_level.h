#pragma once
// The confidence level the bounds of a curve actually have, read back from the curve itself:
// the analysis JSON stores each point's dev, EDF and bounds but not the level asked for, and
// the plot must state the level of the band it draws (also for `result --plot` of a job).

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace mocapnoise::cli::plot {

// Two-sided level (0..1) of the chi-square bounds of `points` (one curve of channels[].curves):
// hi = dev sqrt(edf / chi2_p(edf)) with p = (1 - level) / 2 gives p = P(edf/2, edf dev²/(2 hi²)).
// The median over the points with finite edf, dev and hi; nullopt when no point has them.
std::optional<double> BoundsLevel(const nlohmann::json& points);

// Legend text: "68.3 % bounds", "95 % bounds", or "bounds (level not recorded)".
std::string BoundsLegend(std::optional<double> level);

}  // namespace mocapnoise::cli::plot
