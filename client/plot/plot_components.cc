#include "plot/plot_components.h"

#include <cmath>
#include <cstdlib>
#include <utility>

#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

namespace {

using nlohmann::json;

double Number(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::nan("");
}

// "h₀ = 6.7×10⁻⁶ mm²·s"
std::string Coefficient(const char* symbol, double v, const std::string& unit) {
  std::string s = std::string(symbol) + " = " + FormatValue(v);
  return unit.empty() ? s : s + " " + unit;
}

std::string Spaced(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

ComponentLabel PowerLaw(const std::string& name, const json& fit, const std::string& u,
                        double tau0_s) {
  if (name == "white") {
    // White noise of one-sided PSD h₀ sampled at 1/tau0: variance h₀ f_h with f_h = 1/(2 tau0).
    const double h0 = Number(fit, "h_0");
    const double rate = 1 / tau0_s;
    return {"white noise " + FormatValue(std::sqrt(h0 / (2 * tau0_s))) + Spaced(u) + " per frame",
            Coefficient("h₀", h0, WithTime(u, 2, "·s")) + "; RMS at " + TrimmedValue(rate) + " Hz"};
  }
  if (name == "random_walk") {
    const double h = Number(fit, "h_m2");
    // ADEV of the random walk at 1 s: sqrt(2 pi² h₋₂ / 3).
    return {"random walk " + FormatValue(std::sqrt(2 * M_PI * M_PI * h / 3)) + Spaced(u) +
                " at τ = 1 s",
            Coefficient("h₋₂", h, WithTime(u, 2, "/s"))};
  }
  if (name == "flicker") {
    const double h = Number(fit, "h_m1");
    return {"flicker floor " + FormatValue(std::sqrt(2 * std::log(2.0) * h)) + Spaced(u),
            Coefficient("h₋₁", h, WithTime(u, 2, ""))};
  }
  if (name == "blue") {
    return {"blue noise (flicker PM)",
            Coefficient("h₁", Number(fit, "h_1"), WithTime(u, 2, "·s²"))};
  }
  if (name == "violet") {
    return {"violet noise (white PM)",
            Coefficient("h₂", Number(fit, "h_2"), WithTime(u, 2, "·s³"))};
  }
  if (name == "drift") {
    return {"drift " + FormatValue(Number(fit, "drift")) + Spaced(WithTime(u, 1, "/s")),
            "linear, ADEV = R τ/√2"};
  }
  return {name, ""};
}

}  // namespace

const json& ComponentTerm(const json& fit, const std::string& name) {
  static const json kNull;
  const char* list = name.rfind("gauss_markov_", 0) == 0 ? "gauss_markov"
                     : name.rfind("sinusoid_", 0) == 0   ? "sinusoids"
                                                         : nullptr;
  if (!list) return kNull;
  const int k = std::atoi(name.c_str() + name.find_last_of('_') + 1);
  const auto it = fit.find(list);
  if (it == fit.end() || !it->is_array() || k < 1 || size_t(k) > it->size()) return kNull;
  return (*it)[size_t(k - 1)];
}

ComponentLabel DescribeComponent(const std::string& name, const json& fit, const std::string& unit,
                                 double tau0_s) {
  if (name.rfind("gauss_markov_", 0) == 0) {
    const json& g = ComponentTerm(fit, name);
    if (!g.is_object()) return {"Gauss–Markov", ""};
    const double qc = Number(g, "qc"), tc = Number(g, "tc_s");
    // Stationary standard deviation of the process: sigma_GM = q_c sqrt(T_c / 2).
    return {"Gauss–Markov T_c = " + TrimmedValue(tc) + " s",
            "σ = " + FormatValue(qc * std::sqrt(tc / 2)) + Spaced(unit) + ", " +
                Coefficient("q_c", qc, WithTime(unit, 1, "/√s"))};
  }
  if (name.rfind("sinusoid_", 0) == 0) {
    const json& s = ComponentTerm(fit, name);
    if (!s.is_object()) return {"sinusoid", ""};
    return {"sinusoid " + TrimmedValue(Number(s, "f0_hz")) + " Hz",
            FormatValue(Number(s, "amplitude")) + Spaced(unit) + " peak; AVAR envelope"};
  }
  return PowerLaw(name, fit, unit, tau0_s);
}

const char* ComponentColor(const std::string& name) {
  static const std::pair<const char*, const char*> fixed[] = {
      {"white", "#66a61e"},          {"random_walk", "#7570b3"},    {"flicker", "#a6761d"},
      {"blue", "#1f78b4"},           {"violet", "#e7298a"},         {"drift", "#666666"},
      {"gauss_markov_1", "#1b9e77"}, {"gauss_markov_2", "#d95f02"}, {"gauss_markov_3", "#b15928"},
      {"gauss_markov_4", "#6a3d9a"}, {"sinusoid_1", "#e6ab02"},     {"sinusoid_2", "#8c2d04"}};
  for (const auto& [n, c] : fixed) {
    if (name == n) return c;
  }
  return "#999999";
}

}  // namespace mocapnoise::cli::plot
