// A body's visible marker sets and their orientation-noise gain (docs/method.md §14.4).

#include "body/visible_sets.h"

#include <Eigen/LU>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <map>

#include "body/kabsch.h"
#include "body/so3.h"
#include "util/format.h"

namespace mocapnoise::body {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Per unit white marker variance, the fit's noise with the markers in `mask`: rotation
// covariance J_S^-1, J_S = sum_i |r_i|^2 I - r_i r_i^T about the set's centroid c (least
// squares, small angles), and origin covariance I / n_S + [c]x J_S^-1 [c]x^T (t = p_c - R c:
// the centroid's noise plus the rotation's lever on the offset c of the set from the origin).
struct UnitNoise {
  Eigen::Vector3d rotation, origin;  // diagonals, rad^2 and mm^2 per mm^2
};
UnitNoise PropagatedNoise(std::span<const Eigen::Vector3d> shape, uint64_t mask) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t i = 0; i < shape.size(); ++i) {
    if (!Uses(mask, i)) continue;
    c += shape[i];
    ++n;
  }
  c /= n;
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < shape.size(); ++i) {
    if (!Uses(mask, i)) continue;
    const Eigen::Vector3d r = shape[i] - c;
    j += r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose();
  }
  const Eigen::Matrix3d j_inv = j.inverse();
  Eigen::Matrix3d cross;
  cross << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  const Eigen::Matrix3d origin =
      Eigen::Matrix3d::Identity() / n + cross * j_inv * cross.transpose();
  return {j_inv.diagonal(), origin.diagonal()};
}

struct StepSums {
  Eigen::Matrix<double, 6, 1> sum_sq = Eigen::Matrix<double, 6, 1>::Zero();  // rad^2, mm^2
  int64_t pairs = 0;
};

std::string Fmt(const char* format, double v) { return util::FormatNumber(format, v); }

double Gain(const VisibleSet& s, size_t channel) {
  const double measured =
      channel < 3 ? s.measured_gain[channel] : s.origin_measured_gain[channel - 3];
  const double predicted =
      channel < 3 ? s.predicted_gain[channel] : s.origin_predicted_gain[channel - 3];
  return std::isfinite(measured) ? measured : predicted;
}

// 5 % on the ADEV at tau0: above the scatter of a 1-minute recording's estimate (edf ~ 7000,
// 1 %) and well below what a thin triangle does (issue 15 tester: 3.8 times about one axis).
constexpr double kInflationWarning = 1.05;

// The factor by which the frames fitted with fewer markers raise the white noise of each of
// the six channels rx, ry, rz, tx, ty, tz: sqrt((1 - f) + sum_S f_S g_S^2), f_S a set's share
// of the fitted frames, g_S its measured gain (the predicted one where none was measured).
Eigen::Matrix<double, 6, 1> NoiseInflation(const std::vector<VisibleSet>& sets) {
  int64_t total = 0;
  for (const VisibleSet& s : sets) total += s.frames;
  Eigen::Matrix<double, 6, 1> variance = Eigen::Matrix<double, 6, 1>::Zero();
  for (const VisibleSet& s : sets) {
    const double share = total ? double(s.frames) / double(total) : 0;
    for (size_t c = 0; c < 6; ++c) {
      const double g = Gain(s, c);
      variance(Eigen::Index(c)) += share * g * g;
    }
  }
  return variance.cwiseSqrt();
}

}  // namespace

std::vector<VisibleSet> DescribeVisibleSets(std::span<const Eigen::Vector3d> shape_mm,
                                            const std::vector<std::string>& markers, uint64_t all,
                                            std::span<const uint64_t> masks,
                                            std::span<const size_t> frames,
                                            std::span<const Eigen::Matrix3d> rotations,
                                            std::span<const Eigen::Vector3d> origins_mm) {
  std::map<uint64_t, int64_t> count;
  std::map<uint64_t, StepSums> steps;
  for (size_t j = 0; j < masks.size(); ++j) {
    ++count[masks[j]];
    if (j > 0 && frames[j] == frames[j - 1] + 1 && masks[j] == masks[j - 1]) {
      Eigen::Matrix<double, 6, 1> step;
      step << Log(rotations[j - 1].transpose() * rotations[j]),
          rotations[j - 1].transpose() * (origins_mm[j] - origins_mm[j - 1]);
      StepSums& s = steps[masks[j]];
      s.sum_sq += step.cwiseProduct(step);
      ++s.pairs;
    }
  }
  const UnitNoise full = PropagatedNoise(shape_mm, all);
  const StepSums& full_steps = steps[all];
  std::vector<VisibleSet> sets;
  for (const auto& [mask, frames_of_set] : count) {
    VisibleSet v;
    for (size_t i = 0; i < markers.size(); ++i) {
      if (Uses(mask, i)) v.markers.push_back(markers[i]);
    }
    v.frames = frames_of_set;
    const UnitNoise own = PropagatedNoise(shape_mm, mask);
    const StepSums& s = steps[mask];
    v.measured_pairs = s.pairs;
    const bool measurable =
        s.pairs >= VisibleSet::kMinGainPairs && full_steps.pairs >= VisibleSet::kMinGainPairs;
    for (Eigen::Index c = 0; c < 6; ++c) {
      const double full_ms = full_steps.sum_sq(c) / double(full_steps.pairs);
      const double measured =
          measurable && full_ms > 0 ? std::sqrt(s.sum_sq(c) / double(s.pairs) / full_ms) : kNan;
      const auto a = size_t(c % 3);
      if (c < 3) {
        v.predicted_gain[a] = std::sqrt(own.rotation(c) / full.rotation(c));
        v.measured_gain[a] = measured;
      } else {
        v.origin_predicted_gain[a] = std::sqrt(own.origin(c - 3) / full.origin(c - 3));
        v.origin_measured_gain[a] = measured;
      }
    }
    if (mask == all) {
      v.predicted_gain = v.origin_predicted_gain = {1, 1, 1};
      if (measurable) v.measured_gain = v.origin_measured_gain = {1, 1, 1};
    }
    sets.push_back(std::move(v));
  }
  const size_t n_all = size_t(std::popcount(all));
  std::stable_sort(sets.begin(), sets.end(), [&](const VisibleSet& a, const VisibleSet& b) {
    const bool a_all = a.markers.size() == n_all, b_all = b.markers.size() == n_all;
    if (a_all != b_all) return a_all;
    return a.frames > b.frames;
  });
  return sets;
}

std::optional<std::string> VisibleSetWarning(const std::string& body,
                                             const std::vector<VisibleSet>& sets) {
  if (sets.size() < 2) return std::nullopt;
  const Eigen::Matrix<double, 6, 1> inflation = NoiseInflation(sets);
  Eigen::Index worst_channel = 0;
  if (inflation.maxCoeff(&worst_channel) <= kInflationWarning) return std::nullopt;
  const char* channels[] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  const auto channel = size_t(worst_channel);
  const size_t all = sets[0].markers.size();
  int64_t total = 0, partial = 0;
  for (const VisibleSet& s : sets) total += s.frames;
  std::string worst;
  size_t worst_count = 0;
  double worst_gain = 0;
  bool measured = false;
  for (size_t i = 1; i < sets.size(); ++i) {
    const VisibleSet& s = sets[i];
    partial += s.frames;
    const double g = Gain(s, channel);
    if (g > worst_gain) {
      worst_gain = g;
      worst_count = s.markers.size();
      measured = std::isfinite(channel < 3 ? s.measured_gain[channel]
                                           : s.origin_measured_gain[channel - 3]);
      worst.clear();
      for (const std::string& name : s.markers) worst += (worst.empty() ? "" : ",") + name;
    }
  }
  std::string others;
  for (size_t c = 0; c < 6; ++c) {
    if (c == channel || inflation(Eigen::Index(c)) <= kInflationWarning) continue;
    others += std::string(others.empty() ? "" : ", ") + body + "." + channels[c] + "'s by " +
              Fmt("%.0f", 100 * (inflation(Eigen::Index(c)) - 1)) + " %";
  }
  const std::string what = channel < 3 ? std::string("the orientation about ") + "xyz"[channel]
                                       : std::string("the origin along ") + "xyz"[channel - 3];
  const std::string share = Fmt("%.1f", 100.0 * double(partial) / double(total));
  return body + ": " + std::to_string(partial) + " frames (" + share +
         " %) are fitted with fewer than its " + std::to_string(all) + " markers; with only " +
         worst + " " + what + " is " + Fmt("%.2g", worst_gain) + " times as noisy as with all (" +
         (measured ? "measured" : "predicted from the shape") + "), which raises " + body + "." +
         channels[channel] + "'s white noise by about " +
         Fmt("%.0f", 100 * (inflation(worst_channel) - 1)) + " %" +
         (others.empty() ? "" : " (" + others + ")") +
         " before the Hampel filter, which may replace some such frames as outliers. "
         "bodies[].visible_sets in --json lists every set; --body-min-markers " +
         std::to_string(worst_count + 1) + " makes frames with fewer markers gaps instead";
}

namespace {

// fit_rms level of k markers relative to white marker noise: its mean square is
// sigma^2 (3k - 6) / k (3k coordinates, 6 pose parameters; docs/method.md §14.1).
double FitRmsLevel(size_t k) { return std::sqrt(double(3 * k - 6) / double(k)); }

// Thresholds of FitRmsLevelWarning: a level 5 % off in at least 1 % of the frames.
constexpr double kFitRmsLevelChange = 0.05;
constexpr double kFitRmsMinShare = 0.01;

}  // namespace

std::optional<std::string> FitRmsLevelWarning(const std::string& body,
                                              const std::vector<VisibleSet>& sets) {
  if (sets.size() < 2) return std::nullopt;
  const size_t all = sets[0].markers.size();
  int64_t total = 0, partial = 0;
  for (const VisibleSet& s : sets) total += s.frames;
  const VisibleSet* largest = nullptr;
  for (size_t i = 1; i < sets.size(); ++i) {
    const VisibleSet& s = sets[i];
    if (std::abs(FitRmsLevel(s.markers.size()) / FitRmsLevel(all) - 1) <= kFitRmsLevelChange)
      continue;
    partial += s.frames;
    if (!largest || s.frames > largest->frames) largest = &s;
  }
  if (!largest || double(partial) < kFitRmsMinShare * double(total)) return std::nullopt;
  const size_t k = largest->markers.size();
  return body + ".fit_rms: " + std::to_string(partial) + " frames (" +
         Fmt("%.1f", 100.0 * double(partial) / double(total)) +
         " %) are fitted with fewer of its " + std::to_string(all) +
         " markers, where the same marker noise gives another fit_rms level (" +
         Fmt("%.2f", FitRmsLevel(k) / FitRmsLevel(all)) + " times with " + std::to_string(k) +
         ": sqrt((3k - 6) / k) per marker noise): " + body +
         ".fit_rms steps with the visibility and its deviations count the steps as noise. "
         "Compare it between recordings with the same visibility; --body-min-markers " +
         std::to_string(all) + " makes such frames gaps (in every channel of " + body + ")";
}

}  // namespace mocapnoise::body
