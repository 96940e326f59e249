#include "plot/plot_layout.h"

#include <algorithm>

#include "mocapnoise/stability.h"

namespace mocapnoise::cli::plot {

using nlohmann::json;

namespace {
int Rank(const std::string& estimator) {
  const auto e = ParseEstimator(estimator);
  return e ? int(*e) : 100;
}
}  // namespace

Layout LayOut(const json& analysis) {
  std::vector<std::vector<PanelRef>> per_channel;
  size_t estimators = 0;
  const json& channels = analysis.at("channels");
  for (size_t c = 0; c < channels.size(); ++c) {
    const auto curves = channels[c].find("curves");
    if (curves == channels[c].end() || !curves->is_object() || curves->empty()) continue;
    std::vector<PanelRef> row;
    for (auto it = curves->begin(); it != curves->end(); ++it) {
      if (it.value().is_array() && !it.value().empty()) row.push_back({c, it.key()});
    }
    if (row.empty()) continue;
    // The order of the Estimator enumeration (adev, oadev, mdev, tdev, ...), not the JSON's
    // alphabetical key order.
    std::stable_sort(row.begin(), row.end(), [](const PanelRef& a, const PanelRef& b) {
      return Rank(a.estimator) < Rank(b.estimator);
    });
    estimators = std::max(estimators, row.size());
    per_channel.push_back(std::move(row));
  }
  Layout layout;
  std::vector<std::optional<PanelRef>> slots;
  if (estimators <= 1) {
    layout.columns = int(std::min<size_t>(3, std::max<size_t>(1, per_channel.size())));
    for (auto& row : per_channel) slots.emplace_back(std::move(row.front()));
  } else {
    layout.columns = int(std::min<size_t>(kMaxColumns, estimators));
    const size_t cols = size_t(layout.columns);
    for (auto& row : per_channel) {
      for (auto& p : row) slots.emplace_back(std::move(p));
      while (slots.size() % cols != 0) slots.emplace_back(std::nullopt);
    }
  }
  const size_t per_page = size_t(layout.columns) * kRowsPerPage;
  for (size_t first = 0; first < slots.size(); first += per_page) {
    const size_t last = std::min(slots.size(), first + per_page);
    layout.pages.emplace_back(slots.begin() + long(first), slots.begin() + long(last));
  }
  return layout;
}

std::string PagePath(const std::string& path, int page) {
  if (page <= 1) return path;
  const size_t slash = path.find_last_of("/\\");
  const size_t dot = path.find_last_of('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash) &&
                       dot > (slash == std::string::npos ? 0 : slash + 1);
  const std::string suffix = "-" + std::to_string(page);
  return has_ext ? path.substr(0, dot) + suffix + path.substr(dot) : path + suffix;
}

}  // namespace mocapnoise::cli::plot
