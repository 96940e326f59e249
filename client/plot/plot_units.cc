#include "plot/plot_units.h"

#include "mocapnoise/report/analysis_csv.h"

namespace mocapnoise::cli::plot {

std::string ChannelUnit(const nlohmann::json& channel) {
  const auto it = channel.find("unit");
  if (it == channel.end() || !it->is_string()) return kDefaultUnit;
  return it->get<std::string>();
}

std::string DeviationUnit(const std::string& unit, const std::string& data_type,
                          const std::string& estimator) {
  return report::DeviationUnit(unit, data_type, estimator);  // one rule for CSV and plot
}

}  // namespace mocapnoise::cli::plot
