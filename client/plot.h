#pragma once
// SVG plots of analysis results: log-log deviation curves with their confidence band, the
// fitted total and each component dashed, one panel per channel.

#include <nlohmann/json.hpp>
#include <string>

namespace mocapnoise::cli {

// Renders from the analysis JSON (schema mocapnoise.analysis/1), so `result --plot` of the
// server can reuse it. Plots the first estimator of each channel.
std::string PlotSvg(const nlohmann::json& analysis);

}  // namespace mocapnoise::cli
