#include "mocapnoise/static_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "util/format.h"

namespace mocapnoise {

bool StaticCheckOptions::IsValid(std::string* error) const {
  if (!(limit_mm > 0) || !std::isfinite(limit_mm)) {
    if (error) *error = "the static limit must be a positive number of mm";
    return false;
  }
  return true;
}

std::string_view StaticVerdictName(StaticVerdict v) {
  switch (v) {
    case StaticVerdict::kStatic:
      return "static";
    case StaticVerdict::kNotStatic:
      return "not_static";
    default:
      return "not_checked";
  }
}

double MillimetresPer(std::string_view unit) {
  if (unit == "mm") return 1;
  if (unit == "cm") return 10;
  if (unit == "m") return 1000;
  if (unit == "in") return 25.4;
  return 0;
}

namespace {

constexpr double kBlockS = 0.1;

double Median(std::vector<double>& v) {
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  if (v.size() % 2) return v[h];
  const double hi = v[h];
  return 0.5 * (*std::max_element(v.begin(), v.begin() + h) + hi);
}

using Point = std::array<double, 3>;

double Distance(const Point& a, const Point& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                   (a[2] - b[2]) * (a[2] - b[2]));
}

// Block medians (time of the block centre, position) of one marker's valid frames.
void BlockMedians(const MarkerTrack& m, size_t frames, double rate_hz, std::vector<double>* t_s,
                  std::vector<Point>* p) {
  const auto block = size_t(std::max<long long>(1, std::llround(kBlockS * rate_hz)));
  std::array<std::vector<double>, 3> axis;
  for (size_t start = 0; start < frames; start += block) {
    const size_t end = std::min(frames, start + block);
    for (auto& a : axis) a.clear();
    for (size_t f = start; f < end; ++f) {
      if (!m.valid(f)) continue;
      axis[0].push_back(m.x[f]);
      axis[1].push_back(m.y[f]);
      axis[2].push_back(m.z[f]);
    }
    if (axis[0].empty()) continue;
    t_s->push_back(0.5 * double(start + end - 1) / rate_hz);
    p->push_back({Median(axis[0]), Median(axis[1]), Median(axis[2])});
  }
}

MarkerMotion Motion(const MarkerTrack& m, const std::vector<double>& t, std::vector<Point>& p,
                    double mm) {
  MarkerMotion out;
  out.label = m.label;
  for (uint8_t f : m.flags) out.valid += (f & kSampleValid) ? 1 : 0;
  out.displacement_mm = mm * Distance(p.front(), p.back());
  Point ref;
  std::vector<double> v(p.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < p.size(); ++i) v[i] = p[i][a];
    ref[a] = Median(v);
  }
  double tm = 0;
  for (double x : t) tm += x;
  tm /= double(t.size());
  double stt = 0;
  for (double x : t) stt += (x - tm) * (x - tm);
  double slope2 = 0;
  for (int a = 0; a < 3; ++a) {
    double pm = 0, stp = 0;
    for (const Point& q : p) pm += q[a];
    pm /= double(p.size());
    for (size_t i = 0; i < p.size(); ++i) stp += (t[i] - tm) * (p[i][a] - pm);
    const double s = stt > 0 ? stp / stt : 0;
    slope2 += s * s;
  }
  out.drift_mm_per_s = mm * std::sqrt(slope2);
  for (const Point& q : p) out.excursion_mm = std::max(out.excursion_mm, mm * Distance(q, ref));
  return out;
}

std::string Mm(double v) { return util::FormatNumber("%.3g mm", v); }

}  // namespace

StaticCheck CheckStatic(const Recording& rec, const StaticCheckOptions& options) {
  StaticCheck c;
  c.limit_mm = options.limit_mm;
  c.allow_motion = options.allow_motion;
  for (const MarkerTrack& m : rec.markers) {
    // A marker the reader was told not to decode (ReadOptions::channels) has no track.
    if (m.flags.size() != rec.frames) continue;
    const double mm = MillimetresPer(m.unit.empty() ? rec.unit : m.unit);
    if (mm == 0 || !(rec.rate_hz > 0)) continue;
    std::vector<double> t;
    std::vector<Point> p;
    BlockMedians(m, rec.frames, rec.rate_hz, &t, &p);
    if (p.size() < 2) continue;
    c.markers.push_back(Motion(m, t, p, mm));
    const MarkerMotion& mo = c.markers.back();
    const double moved = std::max(mo.displacement_mm, mo.excursion_mm);
    if (c.worst_marker.empty() || moved > c.max_displacement_mm) {
      c.max_displacement_mm = moved;
      c.worst_marker = mo.label;
    }
  }
  if (c.markers.empty()) {
    c.verdict = StaticVerdict::kNotChecked;
    c.reason = "no marker positions in a length unit with two valid 0.1 s blocks";
    return c;
  }
  if (c.max_displacement_mm > c.limit_mm) {
    c.verdict = StaticVerdict::kNotStatic;
    c.reason = "marker " + c.worst_marker + " moved " + Mm(c.max_displacement_mm) + " (limit " +
               Mm(c.limit_mm) + "): the curves describe motion, not noise";
  } else {
    c.verdict = StaticVerdict::kStatic;
  }
  return c;
}

}  // namespace mocapnoise
