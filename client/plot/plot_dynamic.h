#pragma once
// The SVG of a dynamic Allan deviation (analyze --dynamic): per channel, the deviation at
// every other octave tau of each window against the window's mid time, one line per tau, with
// the change points (red, labelled with their ratio) and the Hampel filter's gross events
// (orange ticks on the time axis).

#include <nlohmann/json.hpp>
#include <string>

namespace mocapnoise::cli::plot {

// The file beside a plot at `path`: "p.svg" -> "p-dynamic.svg".
std::string DynamicPlotPath(const std::string& path);
// True when some channel of the analysis JSON has a dynamic result.
bool HasDynamic(const nlohmann::json& analysis);
// One SVG document, a panel per channel with a dynamic result.
std::string DynamicPlot(const nlohmann::json& analysis);

}  // namespace mocapnoise::cli::plot
