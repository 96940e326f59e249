#pragma once
// SVG of a study (mocapnoise.study/1, `compare --plot`): per channel a row of three panels —
// the family of curves with their confidence bands, coloured and listed in the order of the
// label (the paper's Figs. 12–13), more-is-worse anomalies ringed in red; and the power-law
// coefficients of the fits against the label on a log axis and on a linear one (Figs. 14–15).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mocapnoise::cli::plot {

// The SVG of `channels` (empty: every channel of the study), one row each.
std::string StudySvg(const nlohmann::json& study, const std::vector<std::string>& channels);

// "study-M1.x.svg", "study-dist_M1_M2_.svg": a file name for one channel's plot.
std::string StudyFileName(const std::string& channel);

}  // namespace mocapnoise::cli::plot
