// Tau grids. Stable32's octave and decade sets, and its stop ratios (Riley, "Evolution of
// frequency stability analysis software", Table III, as listed in refdata README).

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>

#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

bool ParseList(std::string_view text, std::vector<double>* out, std::string* error) {
  out->clear();
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view item = text.substr(start, end - start);
    double v;
    auto [ptr, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || ptr != item.data() + item.size() ||
        !std::isfinite(v) || v <= 0) {
      if (error) *error = "'" + std::string(item) + "' is not a positive number";
      return false;
    }
    out->push_back(v);
    start = end + 1;
  }
  return !out->empty();
}

}  // namespace

std::optional<TauGrid> TauGrid::Parse(std::string_view spec, std::string* error) {
  TauGrid g;
  if (spec == "octave") return g;
  if (spec == "decade") {
    g.kind = Kind::kDecade;
    return g;
  }
  if (spec == "all") {
    g.kind = Kind::kAll;
    return g;
  }
  if (spec.starts_with("per-decade:")) {
    std::string_view n = spec.substr(11);
    int v = 0;
    auto [ptr, ec] = std::from_chars(n.data(), n.data() + n.size(), v);
    if (ec != std::errc() || ptr != n.data() + n.size() || v < 1 || v > 1000) {
      if (error) *error = "per-decade:N needs an integer N from 1 to 1000";
      return std::nullopt;
    }
    g.kind = Kind::kPerDecade;
    g.per_decade = v;
    return g;
  }
  if (spec.starts_with("m:")) {
    g.kind = Kind::kFactors;
    if (!ParseList(spec.substr(2), &g.values, error)) return std::nullopt;
    for (double v : g.values) {
      if (v != std::floor(v)) {
        if (error) *error = "averaging factors must be whole numbers, got " + std::to_string(v);
        return std::nullopt;
      }
    }
    return g;
  }
  if (spec.starts_with("s:")) {
    g.kind = Kind::kSeconds;
    if (!ParseList(spec.substr(2), &g.values, error)) return std::nullopt;
    return g;
  }
  if (error) {
    *error = "unknown tau grid '" + std::string(spec) +
             "' (use octave, decade, all, per-decade:N, m:1,2,... or s:0.1,1,...)";
  }
  return std::nullopt;
}

std::vector<int64_t> TauGrid::Factors(Estimator e, int64_t nx, double tau0_s) const {
  const int64_t max_af = std::max<int64_t>(1, MaxAveragingFactor(e, nx));
  std::set<int64_t> out;
  switch (kind) {
    case Kind::kOctave:
      for (int64_t m = 1; m <= max_af; m *= 2) out.insert(m);
      break;
    case Kind::kDecade:
      for (int64_t d = 1; d <= max_af; d *= 10) {
        for (int64_t k : {1, 2, 4}) {
          if (d * k <= max_af) out.insert(d * k);
        }
      }
      break;
    case Kind::kAll: {
      // Every m while steps of a ~400-point log grid are below one, then that grid.
      const double ratio = std::exp(std::log(double(std::max<int64_t>(max_af, 2))) / 400.0);
      double m = 1;
      while (m <= double(max_af)) {
        out.insert(int64_t(std::llround(m)));
        m = std::max(std::floor(m) + 1, m * ratio);
      }
      break;
    }
    case Kind::kPerDecade:
      for (int k = 0;; ++k) {
        double m = std::round(std::pow(10.0, double(k) / per_decade));
        if (m > double(max_af)) break;
        out.insert(int64_t(m));
      }
      break;
    case Kind::kFactors:
      for (double v : values) out.insert(int64_t(v));
      break;
    case Kind::kSeconds:
      for (double s : values) {
        double m = std::round(s / tau0_s);
        if (m >= 1) out.insert(int64_t(m));
      }
      break;
  }
  return {out.begin(), out.end()};
}

}  // namespace mocapnoise
