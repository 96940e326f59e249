#include "io/time_column.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "io/column_units.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "util/format.h"

namespace mocapnoise::io_internal {
namespace {

constexpr double kGridTolerance = 0.2;  // of the median interval
constexpr double kLongInterval = 5.0;   // medians: "long" intervals in the statistics

bool IsTimeName(const std::string& base) {
  return base == "time" || base == "t" || base == "timestamp" || base == "elapsed" ||
         base == "time_s" || base == "seconds";
}

bool IsFrameName(const std::string& base) {
  return base == "frame" || base == "frame#" || base == "frames" || base == "index";
}

std::string Ms(double s) { return util::FormatNumber("%.4g ms", s * 1e3); }

std::string Seconds(double s) { return util::FormatNumber("%.9g s", s); }

}  // namespace

std::optional<TimeColumn> FindTimeColumn(const std::vector<std::string>& headers) {
  std::optional<TimeColumn> found, frames;
  for (size_t c = 0; c < headers.size(); ++c) {
    const HeaderUnit hu = UnitFromHeader(headers[c]);
    const std::string base = Lower(hu.base), unit = Lower(hu.unit);
    if (IsFrameName(base) && (unit.empty() || unit == "frames")) {
      frames = TimeColumn{c, "frames", 0};
    } else if (IsTimeName(base)) {
      if (unit.empty() || unit == "s" || unit == "sec") {
        found = TimeColumn{c, "s", 1};
      } else if (unit == "ms") {
        found = TimeColumn{c, "ms", 1e-3};
      } else if (unit == "us" || unit == "µs") {
        found = TimeColumn{c, "us", 1e-6};
      } else if (unit == "ns") {
        found = TimeColumn{c, "ns", 1e-9};
      }
    }
  }
  return found ? found : frames;  // a time column wins over frame numbers
}

GridPlacement PlaceOnGrid(const std::vector<double>& t_s, const std::string& file,
                          FilePosition where, const std::string& column) {
  GridPlacement g;
  g.timing.column = column;
  const size_t n = t_s.size();
  std::vector<double> d;
  d.reserve(n);
  for (size_t i = 1; i < n; ++i) {
    const double dt = t_s[i] - t_s[i - 1];
    if (!(std::isfinite(t_s[i]) && dt > 0)) {
      throw InputError(
          file, where,
          "a time column '" + column + "' that increases from row to row (or pass --rate HZ)",
          "data row " + std::to_string(i + 1) + ": " + Seconds(t_s[i - 1]) + " then " +
              Seconds(t_s[i]));
    }
    d.push_back(dt);
  }
  g.timing.intervals = int64_t(d.size());
  if (d.empty()) {
    g.regular = false;
    return g;
  }
  std::vector<double> sorted = d;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double med = sorted[sorted.size() / 2];
  double sum = 0;
  g.timing.min_interval_s = d[0];
  g.timing.max_interval_s = d[0];
  int64_t steps = 0;
  for (double dt : d) {
    sum += dt;
    g.timing.min_interval_s = std::min(g.timing.min_interval_s, dt);
    g.timing.max_interval_s = std::max(g.timing.max_interval_s, dt);
    if (dt > kLongInterval * med) ++g.timing.long_intervals;
    const double k = std::round(dt / med);
    if (k < 1 || std::abs(dt - k * med) > kGridTolerance * med) ++g.timing.off_grid;
    steps += int64_t(std::max(1.0, k));
  }
  g.timing.median_interval_s = med;
  g.timing.mean_interval_s = sum / double(d.size());
  g.regular = g.timing.off_grid == 0;
  if (!g.regular) return g;
  // The grid step from the whole span, then each sample's grid point from its own time.
  const double step = (t_s.back() - t_s.front()) / double(steps);
  g.rate_hz = 1.0 / step;
  g.grid_index.resize(n);
  for (size_t i = 0; i < n; ++i) g.grid_index[i] = std::llround((t_s[i] - t_s[0]) / step);
  g.grid_points = g.grid_index.back() + 1;
  g.timing.missing_samples = g.grid_points - int64_t(n);
  return g;
}

int64_t ResampledPoints(const std::vector<double>& t_s, double rate_hz) {
  if (t_s.empty()) return 0;
  return int64_t(std::floor((t_s.back() - t_s.front()) * rate_hz + 0.5)) + 1;
}

std::vector<double> ResampleOntoGrid(const std::vector<double>& t_s,
                                     const std::vector<double>& values, double rate_hz,
                                     double max_gap_s) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int64_t cells = ResampledPoints(t_s, rate_hz);
  std::vector<double> sum(size_t(cells), 0.0);
  std::vector<int32_t> count(size_t(cells), 0);
  for (size_t i = 0; i < t_s.size(); ++i) {
    if (std::isnan(values[i])) continue;
    const auto c = int64_t(std::floor((t_s[i] - t_s[0]) * rate_hz + 0.5));
    if (c < 0 || c >= cells) continue;
    sum[size_t(c)] += values[i];
    ++count[size_t(c)];
  }
  std::vector<double> out;
  out.reserve(size_t(cells) + 1);  // PhaseData appends a point in place
  out.resize(size_t(cells), nan);
  for (size_t c = 0; c < out.size(); ++c) {
    if (count[c] > 0) out[c] = sum[c] / count[c];
  }
  // Bridge short runs of empty cells between two filled ones.
  const auto max_run = int64_t(std::floor(max_gap_s * rate_hz + 1e-9));
  int64_t last = -1;
  for (int64_t c = 0; c < cells; ++c) {
    if (std::isnan(out[size_t(c)])) continue;
    const int64_t run = c - last - 1;
    if (last >= 0 && run > 0 && run <= max_run) {
      const double a = out[size_t(last)], b = out[size_t(c)];
      for (int64_t k = 1; k <= run; ++k) {
        out[size_t(last + k)] = a + (b - a) * double(k) / double(run + 1);
      }
    }
    last = c;
  }
  return out;
}

std::string DescribeIntervals(const SampleTiming& t) {
  return "intervals median " + Ms(t.median_interval_s) + ", mean " + Ms(t.mean_interval_s) +
         ", min " + Ms(t.min_interval_s) + ", max " + Ms(t.max_interval_s) + "; " +
         std::to_string(t.long_intervals) + " over 5 medians, " + std::to_string(t.off_grid) +
         " of " + std::to_string(t.intervals) + " off the median's grid (20 %)";
}

int64_t CheckedResampledPoints(const std::vector<double>& t_s, double resample_hz,
                               uint64_t max_frames, const std::string& file) {
  const int64_t points = ResampledPoints(t_s, resample_hz);
  if (uint64_t(points) > max_frames) {
    throw InputError(file, FilePosition::None(),
                     "at most " + std::to_string(max_frames) + " resampled points",
                     std::to_string(points));
  }
  return points;
}

void NoteResampling(GridPlacement& g, const std::string& column, double resample_hz,
                    double max_gap_s, std::vector<std::string>& warnings) {
  const auto number = [](double v) { return util::FormatNumber("%g", v); };
  g.timing.resampled_hz = resample_hz;
  g.timing.method = "cell means on a " + number(resample_hz) +
                    " Hz grid; runs of empty cells up to " + number(max_gap_s) +
                    " s bridged linearly, longer ones kept as gaps";
  warnings.push_back("column " + column + ": " + DescribeIntervals(g.timing) + "; resampled onto " +
                     number(resample_hz) + " Hz");
}

void RefuseIrregularTimes(const GridPlacement& g, const std::string& column,
                          const std::string& file, FilePosition last) {
  throw InputError(file, last,
                   "regular sample times in column '" + column +
                       "' (each interval within 20 % of a whole multiple of the median), or "
                       "--resample HZ to put them on a grid",
                   DescribeIntervals(g.timing));
}

void CheckGridPoints(const GridPlacement& g, uint64_t max_frames, const std::string& file,
                     FilePosition last) {
  if (uint64_t(g.grid_points) > max_frames) {
    throw InputError(file, last, "at most " + std::to_string(max_frames) + " frames on the grid",
                     std::to_string(g.grid_points));
  }
}

}  // namespace mocapnoise::io_internal
