// BodiesStillness: how far each rigid body turned and moved, from its pose channels.

#include "analysis/body_stillness.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

namespace mocapnoise::analysis {

namespace {

// The column `name` in `unit` with a value per frame, else null.
const SignalColumn* FindColumn(const Recording& rec, const std::string& name,
                               const std::string& unit) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name && c.unit == unit && c.values.size() == rec.frames) return &c;
  }
  return nullptr;
}

double MedianOf(std::vector<double> v) {
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(h), v.end());
  if (v.size() % 2) return v[h];
  return 0.5 * (*std::max_element(v.begin(), v.begin() + std::ptrdiff_t(h)) + v[h]);
}

// A vector series fed to a StillnessBuilder, kept for the blocks' distances from the median.
struct Series {
  StillnessBuilder builder;
  TrackStillness figures;
  std::array<double, 3> median{};

  Series(double rate_hz, const std::array<const SignalColumn*, 3>& axes, size_t frames)
      : builder(rate_hz) {
    builder.ReserveFrames(frames);
    for (size_t k = 0; k < frames; ++k) {
      const double x = axes[0]->values[k], y = axes[1]->values[k], z = axes[2]->values[k];
      builder.Add(std::isfinite(x) && std::isfinite(y) && std::isfinite(z), x, y, z);
    }
    figures = builder.Finish();
    const auto& m = builder.BlockMedians();
    for (size_t a = 0; a < 3; ++a) {
      std::vector<double> v;
      v.reserve(m.size());
      for (const auto& p : m) v.push_back(p[a]);
      if (!v.empty()) median[a] = MedianOf(v);
    }
  }
  double Moved() const { return std::max(figures.displacement, figures.excursion); }
  // Whether block b's median is more than `limit` from the median pose.
  bool Beyond(size_t b, double limit) const {
    const auto& p = builder.BlockMedians()[b];
    return std::hypot(p[0] - median[0], p[1] - median[1], p[2] - median[2]) > limit;
  }
};

}  // namespace

std::vector<BodyStillness> BodiesStillness(const Recording& rec,
                                           const StaticCheckOptions& options) {
  std::vector<BodyStillness> out;
  if (!(rec.rate_hz > 0)) return out;
  for (const SignalColumn& c : rec.columns) {
    if (!c.name.ends_with(".rx") || c.name.size() < 4) continue;
    const std::string body = c.name.substr(0, c.name.size() - 3);
    const std::array<const SignalColumn*, 3> r = {FindColumn(rec, body + ".rx", "mrad"),
                                                  FindColumn(rec, body + ".ry", "mrad"),
                                                  FindColumn(rec, body + ".rz", "mrad")};
    if (!r[0] || !r[1] || !r[2]) continue;
    const Series rot(rec.rate_hz, r, rec.frames);
    if (rot.figures.blocks < 2) continue;
    BodyStillness b;
    b.name = body;
    b.valid = rot.figures.valid;
    b.displacement_mrad = rot.figures.displacement;
    b.drift_mrad_per_s = rot.figures.drift_per_s;
    b.excursion_mrad = rot.figures.excursion;
    const std::array<const SignalColumn*, 3> t = {FindColumn(rec, body + ".tx", "mm"),
                                                  FindColumn(rec, body + ".ty", "mm"),
                                                  FindColumn(rec, body + ".tz", "mm")};
    std::optional<Series> origin;
    if (t[0] && t[1] && t[2]) origin.emplace(rec.rate_hz, t, rec.frames);
    // The origin has a pose wherever the orientation has one: the same blocks.
    if (origin && origin->builder.BlockSpans() != rot.builder.BlockSpans()) origin.reset();
    if (origin) b.origin_moved_mm = origin->Moved();
    const auto& blocks = rot.builder.BlockSpans();
    bool moved = false;
    for (size_t i = 0; i < blocks.size(); ++i) {
      if (!rot.Beyond(i, 0.5 * options.limit_mrad) &&
          !(origin && origin->Beyond(i, 0.5 * options.limit_mm))) {
        continue;
      }
      if (!moved) b.moved_from_frame = int64_t(blocks[i][0] + rec.first_frame_number);
      moved = true;
      b.moved_to_frame = int64_t(blocks[i][1] + rec.first_frame_number);
    }
    out.push_back(b);
  }
  return out;
}

}  // namespace mocapnoise::analysis
