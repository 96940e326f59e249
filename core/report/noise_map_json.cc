#include "mocapnoise/report/noise_map_json.h"

#include <sstream>

#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/result_json.h"

namespace mocapnoise::report {

namespace {

// A spread whose minimum is 0 has no ratio (null), and one whose maximum is 0 (a figure no
// place has, e.g. no random walk anywhere) no worst place either.
nlohmann::json SpreadJson(const NoiseMapSpread& s, const NoiseMap& map) {
  nlohmann::json j = {{"min", s.min},
                      {"median", s.median},
                      {"max", s.max},
                      {"max_over_min", nullptr},
                      {"worst", nullptr},
                      {"worst_mean_mm", nullptr},
                      {"best", map.places[s.best].label}};
  if (s.min > 0) j["max_over_min"] = s.ratio;
  if (s.max > 0) {
    j["worst"] = map.places[s.worst].label;
    j["worst_mean_mm"] = map.places[s.worst].mean_mm;
  }
  return j;
}

}  // namespace

std::string SpreadWords(const NoiseMapSpread& s, const NoiseMap& map, const std::string& figure) {
  if (!(s.max > 0)) return "no worst place: every " + figure + " is 0";
  std::ostringstream ratio;
  ratio << std::setprecision(3) << s.ratio;
  const std::string head =
      s.min > 0 ? "x" + ratio.str() : "0 at " + Escaped(map.places[s.best].label);
  return head + ", worst " + Escaped(map.places[s.worst].label);
}

nlohmann::json NoiseMapToJson(const NoiseMap& map) {
  nlohmann::json j;
  j["schema"] = "mocapnoise.noise_map/1";
  j["estimator"] = map.estimator;
  j["taus_s"] = map.taus_s;
  j["unit"] = map.unit;  // of adev_mm, adev_axes_mm and adev_spread_mm: mm·s for TDEV
  nlohmann::json places = nlohmann::json::array();
  for (const NoiseMapPlace& p : map.places) {
    nlohmann::json e = {{"label", p.label},     {"source", p.source},
                        {"mean_mm", p.mean_mm}, {"valid_frames", p.valid},
                        {"adev_mm", p.adev_mm}, {"adev_axes_mm", p.adev_axes_mm}};
    e["h_0_mm2_s"] = p.h_0 ? nlohmann::json(*p.h_0) : nlohmann::json();
    e["h_m2_mm2_per_s"] = p.h_m2 ? nlohmann::json(*p.h_m2) : nlohmann::json();
    places.push_back(std::move(e));
  }
  j["places"] = std::move(places);
  nlohmann::json spread = nlohmann::json::array();
  for (size_t t = 0; t < map.adev.size(); ++t) {
    nlohmann::json s = SpreadJson(map.adev[t], map);
    s["tau_s"] = map.taus_s[t];
    spread.push_back(std::move(s));
  }
  j["adev_spread_mm"] = std::move(spread);
  j["h_0_spread_mm2_s"] = map.h_0 ? SpreadJson(*map.h_0, map) : nlohmann::json();
  j["h_m2_spread_mm2_per_s"] = map.h_m2 ? SpreadJson(*map.h_m2, map) : nlohmann::json();
  j["cameras_mm"] = map.cameras_mm;
  nlohmann::json checks = nlohmann::json::array();
  for (const auto& [path, check] : map.static_checks) {
    nlohmann::json c = StaticCheckToJson(check);
    c["path"] = path;
    checks.push_back(std::move(c));
  }
  j["static_checks"] = std::move(checks);
  j["incomplete"] = map.incomplete;
  j["warnings"] = map.warnings;
  return j;
}

}  // namespace mocapnoise::report
