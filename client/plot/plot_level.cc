#include "plot/plot_level.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "mocapnoise/stability.h"

namespace mocapnoise::cli::plot {

std::optional<double> BoundsLevel(const nlohmann::json& points) {
  std::vector<double> levels;
  for (const auto& p : points) {
    const auto edf = p.find("edf"), dev = p.find("dev"), hi = p.find("hi");
    if (edf == p.end() || dev == p.end() || hi == p.end()) continue;
    if (!edf->is_number() || !dev->is_number() || !hi->is_number()) continue;
    const double nu = edf->get<double>(), d = dev->get<double>(), h = hi->get<double>();
    if (!(nu > 0) || !(d > 0) || !(h > d) || !std::isfinite(nu * h)) continue;
    const double chi = nu * (d / h) * (d / h);
    levels.push_back(1 - 2 * RegularizedGammaP(nu / 2, chi / 2));
  }
  if (levels.empty()) return std::nullopt;
  std::nth_element(levels.begin(), levels.begin() + long(levels.size() / 2), levels.end());
  return levels[levels.size() / 2];
}

std::string BoundsLegend(std::optional<double> level) {
  if (!level) return "bounds (level not recorded)";
  const double percent = std::round(*level * 1000) / 10;
  char buf[48];
  if (percent == std::round(percent)) {
    std::snprintf(buf, sizeof buf, "%.0f %% bounds", percent);
  } else {
    std::snprintf(buf, sizeof buf, "%.1f %% bounds", percent);
  }
  return buf;
}

}  // namespace mocapnoise::cli::plot
