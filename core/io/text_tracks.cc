#include "io/text_tracks.h"

#include <cmath>
#include <limits>

#include "io/time_column.h"

namespace mocapnoise::io_internal {

MarkerTrack EmptyTrack(std::string label) {
  MarkerTrack m;
  m.label = std::move(label);
  return m;
}

void AppendSample(MarkerTrack& m, std::optional<double> x, std::optional<double> y,
                  std::optional<double> z) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool valid = x && y && z && std::isfinite(*x) && std::isfinite(*y) && std::isfinite(*z);
  m.x.push_back(valid ? *x : nan);
  m.y.push_back(valid ? *y : nan);
  m.z.push_back(valid ? *z : nan);
  m.flags.push_back(valid ? kSampleValid : 0);
}

void AppendGapFrames(std::vector<MarkerTrack>& markers, size_t count) {
  for (MarkerTrack& m : markers) {
    for (size_t i = 0; i < count; ++i) AppendSample(m, std::nullopt, std::nullopt, std::nullopt);
  }
}

void SpreadTracksOntoGrid(std::vector<MarkerTrack>& markers, const std::vector<int64_t>& grid_index,
                          int64_t grid_points) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (MarkerTrack& m : markers) {
    MarkerTrack out = EmptyTrack(m.label);
    out.unit = m.unit;
    out.x.assign(size_t(grid_points), nan);
    out.y.assign(size_t(grid_points), nan);
    out.z.assign(size_t(grid_points), nan);
    out.flags.assign(size_t(grid_points), 0);
    for (size_t i = 0; i < grid_index.size() && i < m.x.size(); ++i) {
      const auto g = size_t(grid_index[i]);
      out.x[g] = m.x[i];
      out.y[g] = m.y[i];
      out.z[g] = m.z[i];
      out.flags[g] = m.flags[i];
    }
    m = std::move(out);
  }
}

void ResampleTracks(std::vector<MarkerTrack>& markers, const std::vector<double>& t_s,
                    double rate_hz, double max_gap_s) {
  for (MarkerTrack& m : markers) {
    m.x = ResampleOntoGrid(t_s, m.x, rate_hz, max_gap_s);
    m.y = ResampleOntoGrid(t_s, m.y, rate_hz, max_gap_s);
    m.z = ResampleOntoGrid(t_s, m.z, rate_hz, max_gap_s);
    m.flags.assign(m.x.size(), 0);
    for (size_t i = 0; i < m.x.size(); ++i) {
      const bool valid = std::isfinite(m.x[i]) && std::isfinite(m.y[i]) && std::isfinite(m.z[i]);
      if (valid) {
        m.flags[i] = kSampleValid;
      } else {
        m.x[i] = m.y[i] = m.z[i] = std::numeric_limits<double>::quiet_NaN();
      }
    }
  }
}

}  // namespace mocapnoise::io_internal
