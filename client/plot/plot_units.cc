#include "plot/plot_units.h"

namespace mocapnoise::cli::plot {

std::string ChannelUnit(const nlohmann::json& channel) {
  const auto it = channel.find("unit");
  if (it == channel.end() || !it->is_string()) return kDefaultUnit;
  return it->get<std::string>();
}

std::string DeviationUnit(const std::string& unit, const std::string& data_type,
                          const std::string& estimator) {
  const bool tdev = estimator == "tdev";
  if (data_type != "phase") {
    if (!tdev) return unit;
    return unit.empty() ? "s" : unit + "·s";
  }
  if (tdev) return unit;
  if (unit == "s") return "";  // time error in seconds: fractional frequency
  return unit.empty() ? "1/s" : unit + "/s";
}

}  // namespace mocapnoise::cli::plot
