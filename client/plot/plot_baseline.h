#pragma once
// The room's baseline on a job's panel (docs/method.md §13): where the job's check has a value
// of the panel's channel kind and estimator, the baseline's band geomean * exp(-/+ alert_t *
// sd) at the value's tau behind the curve, a tick at the geomean and the checked value in its
// verdict's colour, so a reader sees at which tau the job left the band.

#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "plot/plot_axes.h"
#include "plot/plot_legend.h"

namespace mocapnoise::cli::plot {

// The band and the checked value's diamond reach this far either side of the value's tau.
inline constexpr double kBaselineMarkHalfWidthPx = 6;

struct BaselineMark {
  std::string key, verdict;
  double tau_s = 0, value_mm = 0, geomean_mm = 0, low_mm = 0, high_mm = 0;
};

// "M1.x" -> "x", "dist(M1,M2)" -> "distance", any other name as it is (the check's kinds).
std::string ChannelKind(const std::string& channel);

// The values of analysis.room_check (as `result --json` has it) that belong on the panel of
// `channel_name` and `estimator`; none without a check or for a not_checked one.
std::vector<BaselineMark> BaselineMarks(const nlohmann::json& analysis,
                                        const std::string& channel_name,
                                        const std::string& estimator);

// The bands, ticks and values (classes 'baseline-band', 'baseline-geomean', 'checked-value');
// the legend entries they need (none for no marks).
std::vector<LegendEntry> DrawBaseline(std::ostream& svg, const Axes& a,
                                      const std::vector<BaselineMark>& marks,
                                      const nlohmann::json& check);

}  // namespace mocapnoise::cli::plot
