#include "io/text_tracks.h"

#include <cmath>
#include <limits>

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

}  // namespace mocapnoise::io_internal
