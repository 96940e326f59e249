#pragma once
// Fit components as a user knows them: "white noise 0.020 mm RMS per frame", "Gauss–Markov
// T_c = 12 s", "sinusoid 0.5 Hz", with their values, and one colour per component.

#include <nlohmann/json.hpp>
#include <string>

namespace mocapnoise::cli::plot {

struct ComponentLabel {
  std::string title;   // first legend line: the name a user knows, with its headline value
  std::string detail;  // second line: the model parameter with its unit
};

// `name` is a key of fit.components.dev ("white", "gauss_markov_2", "sinusoid_1", ...), `fit`
// the channel's fit object, `unit` the unit of the fitted deviation, tau0_s the sample period.
ComponentLabel DescribeComponent(const std::string& name, const nlohmann::json& fit,
                                 const std::string& unit, double tau0_s);

// The parameters of a numbered component in `fit`: gauss_markov_k -> fit.gauss_markov[k-1],
// sinusoid_k -> fit.sinusoids[k-1]; null for other names or a missing entry.
const nlohmann::json& ComponentTerm(const nlohmann::json& fit, const std::string& name);

// The same colour for a component in every panel.
const char* ComponentColor(const std::string& name);

}  // namespace mocapnoise::cli::plot
