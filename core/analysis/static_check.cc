#include "mocapnoise/static_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>
#include <vector>

#include "analysis/body_stillness.h"
#include "util/format.h"

namespace mocapnoise {

bool StaticCheckOptions::IsValid(std::string* error) const {
  if (!(limit_mm > 0) || !std::isfinite(limit_mm)) {
    if (error) *error = "the static limit must be a positive number of mm";
    return false;
  }
  if (!(limit_mrad > 0) || !std::isfinite(limit_mrad)) {
    if (error) *error = "the orientation limit must be a positive number of mrad";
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

// Batcher's odd-even merge sort network on 16 inputs (63 compare-exchanges), as index pairs.
constexpr int kNetworkInputs = 16;
struct NetworkPairs {
  int a[64] = {}, b[64] = {};
  int count = 0;
};
constexpr NetworkPairs MakeNetwork() {
  NetworkPairs n;
  for (int p = 1; p < kNetworkInputs; p *= 2) {
    for (int k = p; k >= 1; k /= 2) {
      for (int j = k % p; j + k < kNetworkInputs; j += 2 * k) {
        for (int i = 0; i < k && i + j + k < kNetworkInputs; ++i) {
          if ((i + j) / (2 * p) == (i + j + k) / (2 * p)) {
            n.a[n.count] = i + j;
            n.b[n.count] = i + j + k;
            ++n.count;
          }
        }
      }
    }
  }
  return n;
}
constexpr NetworkPairs kNetwork = MakeNetwork();

// The median of up to 16 values (a 0.1 s block at up to 165 Hz) by the sorting network: min and
// max without branches, where nth_element mispredicts on every block. The order statistics are
// the same values whatever sorts them, so the median is too.
double SmallMedian(const std::vector<double>& v) {
  double s[kNetworkInputs];
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kNetworkInputs; ++i) s[i] = size_t(i) < v.size() ? v[size_t(i)] : inf;
#pragma GCC unroll 64
  for (int c = 0; c < kNetwork.count; ++c) {
    const double lo = std::min(s[kNetwork.a[c]], s[kNetwork.b[c]]);
    const double hi = std::max(s[kNetwork.a[c]], s[kNetwork.b[c]]);
    s[kNetwork.a[c]] = lo;
    s[kNetwork.b[c]] = hi;
  }
  const size_t h = v.size() / 2;
  return v.size() % 2 ? s[h] : 0.5 * (s[h - 1] + s[h]);
}

// The compare-exchanges of kNetwork that decide the median of n <= 16 values: positions n ..
// 15 would hold +inf, which no pair moves (the pair's minimum stays where it is), so pairs
// reaching them are left out; so are pairs that no later kept pair and neither middle position
// reads (the network pruned backwards from its outputs).
struct MedianNetwork {
  int a[64] = {}, b[64] = {};
  int count = 0;
};
constexpr MedianNetwork MakeMedianNetwork(int n) {
  MedianNetwork m;
  bool needed[kNetworkInputs] = {};
  needed[n / 2] = true;
  if (n % 2 == 0) needed[n / 2 - 1] = true;
  int kept[64] = {};
  int count = 0;
  for (int c = kNetwork.count - 1; c >= 0; --c) {
    const int a = kNetwork.a[c], b = kNetwork.b[c];
    if (b >= n || (!needed[a] && !needed[b])) continue;
    needed[a] = needed[b] = true;
    kept[count++] = c;
  }
  for (int t = count - 1; t >= 0; --t) {
    m.a[m.count] = kNetwork.a[kept[t]];
    m.b[m.count] = kNetwork.b[kept[t]];
    ++m.count;
  }
  return m;
}

using Medians3 = std::array<double, 3>;
using Axes3 = std::array<std::vector<double>, 3>;

// The medians of three axes' N values each (1 <= N <= 16) at once: each compare-exchange of
// the pruned network on (x, y, z) lanes, which compile to packed min and max. The same order
// statistics as SmallMedian's, so the same medians (a zero's sign aside, which no figure of
// the check keeps: they use distances and squares).
template <int N>
Medians3 SmallMedians3(const Axes3& v) {
  static constexpr MedianNetwork kNet = MakeMedianNetwork(N);
  using Lanes = double __attribute__((vector_size(16)));
  Lanes xy[N];
  double z[N];
  for (size_t i = 0; i < size_t(N); ++i) {
    xy[i] = Lanes{v[0][i], v[1][i]};
    z[i] = v[2][i];
  }
#pragma GCC unroll 64
  for (int c = 0; c < kNet.count; ++c) {
    const int a = kNet.a[c], b = kNet.b[c];
    const Lanes p = xy[a], q = xy[b];
    xy[a] = q < p ? q : p;  // std::min and std::max, lane by lane
    xy[b] = p < q ? q : p;
    const double lo = std::min(z[a], z[b]), hi = std::max(z[a], z[b]);
    z[a] = lo;
    z[b] = hi;
  }
  constexpr int h = N / 2;
  if constexpr (N % 2 == 1) {
    return {xy[h][0], xy[h][1], z[h]};
  } else {
    return {0.5 * (xy[h - 1][0] + xy[h][0]), 0.5 * (xy[h - 1][1] + xy[h][1]),
            0.5 * (z[h - 1] + z[h])};
  }
}

template <size_t... I>
constexpr auto MakeMedians3Table(std::index_sequence<I...> /*unused*/) {
  return std::array<Medians3 (*)(const Axes3&), sizeof...(I)>{&SmallMedians3<int(I) + 1>...};
}
constexpr auto kMedians3 = MakeMedians3Table(std::make_index_sequence<kNetworkInputs>());

double Median(std::vector<double>& v) {
  if (!v.empty() && v.size() <= size_t(kNetworkInputs)) return SmallMedian(v);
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

// The figures from the block medians p at times t (two or more), in the coordinate unit.
void Figures(const std::vector<double>& t, const std::vector<Point>& p, TrackStillness& out) {
  out.displacement = Distance(p.front(), p.back());
  Point ref;
  std::vector<double> v;  // filled for each axis: not zeroed first
  v.reserve(p.size());
  for (int a = 0; a < 3; ++a) {
    v.clear();
    for (const Point& q : p) v.push_back(q[a]);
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
  out.drift_per_s = std::sqrt(slope2);
  for (const Point& q : p) out.excursion = std::max(out.excursion, Distance(q, ref));
}

TrackStillness StillnessOf(const MarkerTrack& m, size_t frames, double rate_hz) {
  StillnessBuilder b(rate_hz);
  b.ReserveFrames(frames);
  for (size_t f = 0; f < frames; ++f) b.Add(m.valid(f), m.x[f], m.y[f], m.z[f]);
  return b.Finish();
}

std::string Mm(double v) { return util::FormatNumber("%.3g mm", v); }
std::string Mrad(double v) { return util::FormatNumber("%.3g mrad", v); }

// "body B turned 350 mrad (limit 20 mrad) in frames 120-860", "" when it stayed within limits.
std::string BodyMoved(const BodyStillness& b, const StaticCheck& c) {
  const double turned = std::max(b.displacement_mrad, b.excursion_mrad);
  std::string what;
  if (turned > c.limit_mrad) {
    what = "turned " + Mrad(turned) + " (limit " + Mrad(c.limit_mrad) + ")";
  }
  if (b.origin_moved_mm > c.limit_mm) {
    what += std::string(what.empty() ? "" : " and ") + "moved its origin " + Mm(b.origin_moved_mm) +
            " (limit " + Mm(c.limit_mm) + ")";
  }
  if (what.empty()) return what;
  return "body " + b.name + " " + what + " in frames " + std::to_string(b.moved_from_frame) + "-" +
         std::to_string(b.moved_to_frame);
}

}  // namespace

namespace {
// Frames per 0.1 s block. A rate read from a damaged header can be anything: the block is bounded
// (a longer block than any record just means fewer than two blocks, so no figures) and llround
// never sees a value it cannot represent.
size_t BlockFrames(double rate_hz) {
  constexpr double kMaxBlockFrames = 1e15;
  const double frames = kBlockS * rate_hz;
  if (!(frames >= 1)) return 1;  // also NaN
  return size_t(std::llround(std::min(frames, kMaxBlockFrames)));
}
}  // namespace

StillnessBuilder::StillnessBuilder(double rate_hz)
    : block_(BlockFrames(rate_hz)), rate_hz_(rate_hz) {
  // Reserve no more than a plausible block: the vectors grow if a block is longer.
  constexpr size_t kMaxReserve = 1 << 14;
  for (auto& a : block_axis_) a.reserve(std::min(block_, kMaxReserve));
}

void StillnessBuilder::ReserveFrames(size_t frames) {
  const size_t blocks = frames / block_ + 1;
  t_s_.reserve(blocks);
  frames_.reserve(blocks);
  medians_.reserve(blocks);
}

void StillnessBuilder::EndBlock() {
  const size_t start = frame_ - in_block_;
  in_block_ = 0;
  if (block_axis_[0].empty()) return;
  valid_ += int64_t(block_axis_[0].size());
  t_s_.push_back(0.5 * double(start + frame_ - 1) / rate_hz_);
  frames_.push_back({start, frame_ - 1});
  const size_t n = block_axis_[0].size();  // the three axes hold the same frames
  medians_.push_back(
      n <= size_t(kNetworkInputs)
          ? kMedians3[n - 1](block_axis_)
          : Medians3{Median(block_axis_[0]), Median(block_axis_[1]), Median(block_axis_[2])});
  for (auto& a : block_axis_) a.clear();
}

TrackStillness StillnessBuilder::Finish() {
  if (in_block_ > 0) EndBlock();
  TrackStillness out;
  out.valid = valid_;
  out.blocks = medians_.size();
  if (out.blocks >= 2) Figures(t_s_, medians_, out);
  return out;
}

StaticCheck CheckStatic(const Recording& rec, const StaticCheckOptions& options) {
  StaticCheck c;
  c.limit_mm = options.limit_mm;
  c.limit_mrad = options.limit_mrad;
  c.allow_motion = options.allow_motion;
  for (const MarkerTrack& m : rec.markers) {
    // A marker the reader was told not to decode (ReadOptions::channels) has no track.
    if (m.flags.size() != rec.frames) continue;
    const double mm = MillimetresPer(m.unit.empty() ? rec.unit : m.unit);
    if (mm == 0 || !(rec.rate_hz > 0)) continue;
    const bool whole =
        m.x.size() == rec.frames && m.y.size() == rec.frames && m.z.size() == rec.frames;
    if (!m.stillness && !whole) continue;  // axes left out, and no figures from the reader
    const TrackStillness still =
        m.stillness ? *m.stillness : StillnessOf(m, rec.frames, rec.rate_hz);
    if (still.blocks < 2) continue;
    MarkerMotion mo;
    mo.label = m.label;
    mo.valid = still.valid;
    mo.displacement_mm = mm * still.displacement;
    mo.drift_mm_per_s = mm * still.drift_per_s;
    // max(mm * d) = mm * max(d): rounding is monotone, so this is the old figure exactly.
    mo.excursion_mm = mm * still.excursion;
    c.markers.push_back(mo);
    const double moved = std::max(mo.displacement_mm, mo.excursion_mm);
    if (c.worst_marker.empty() || moved > c.max_displacement_mm) {
      c.max_displacement_mm = moved;
      c.worst_marker = mo.label;
    }
  }
  c.bodies = analysis::BodiesStillness(rec, options);
  for (const BodyStillness& b : c.bodies) {
    const double turned = std::max(b.displacement_mrad, b.excursion_mrad);
    if (c.worst_body.empty() || turned > c.max_rotation_mrad) {
      c.max_rotation_mrad = turned;
      c.worst_body = b.name;
    }
  }
  if (c.markers.empty() && c.bodies.empty()) {
    c.verdict = StaticVerdict::kNotChecked;
    c.reason = "no marker positions in a length unit and no body poses with two valid 0.1 s blocks";
    return c;
  }
  std::string moved;
  if (c.max_displacement_mm > c.limit_mm) {
    moved = "marker " + c.worst_marker + " moved " + Mm(c.max_displacement_mm) + " (limit " +
            Mm(c.limit_mm) + ")";
  }
  for (const BodyStillness& b : c.bodies) {
    const std::string body = BodyMoved(b, c);
    if (!body.empty()) moved += (moved.empty() ? "" : "; ") + body;
  }
  if (!moved.empty()) {
    c.verdict = StaticVerdict::kNotStatic;
    c.reason = moved + ": the curves describe motion, not noise";
  } else {
    c.verdict = StaticVerdict::kStatic;
  }
  return c;
}

}  // namespace mocapnoise
