#pragma once
// The units a plot shows: the channel's own unit from the analysis JSON, and the unit of each
// estimator's deviation.

#include <nlohmann/json.hpp>
#include <string>

namespace mocapnoise::cli::plot {

// The only place the plot assumes a unit: a channel object without a "unit" field.
inline constexpr const char* kDefaultUnit = "mm";

// channels[].unit of the analysis JSON ("" = dimensionless), kDefaultUnit when absent.
std::string ChannelUnit(const nlohmann::json& channel);

// Unit of the deviation `estimator` of data in `unit`: frequency-type data (positions) give
// deviations in the unit and TDEV in unit·s; phase-type data give unit/s and TDEV in the unit.
std::string DeviationUnit(const std::string& unit, const std::string& data_type,
                          const std::string& estimator);

}  // namespace mocapnoise::cli::plot
