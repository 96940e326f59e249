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

// diag(J^-1), J = sum_i |r_i|^2 I - r_i r_i^T over the markers in `mask` about their centroid:
// the orientation variance per unit marker variance (least squares, small angles; §14.4).
Eigen::Vector3d InverseInertiaDiagonal(std::span<const Eigen::Vector3d> shape, uint64_t mask) {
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
  return j.inverse().diagonal();
}

struct StepSums {
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();  // rad^2 per body axis
  int64_t pairs = 0;
};

std::string Fmt(const char* format, double v) { return util::FormatNumber(format, v); }

}  // namespace

std::vector<VisibleSet> DescribeVisibleSets(std::span<const Eigen::Vector3d> shape_mm,
                                            const std::vector<std::string>& markers, uint64_t all,
                                            std::span<const uint64_t> masks,
                                            std::span<const size_t> frames,
                                            std::span<const Eigen::Matrix3d> rotations) {
  std::map<uint64_t, int64_t> count;
  std::map<uint64_t, StepSums> steps;
  for (size_t j = 0; j < masks.size(); ++j) {
    ++count[masks[j]];
    if (j > 0 && frames[j] == frames[j - 1] + 1 && masks[j] == masks[j - 1]) {
      const Eigen::Vector3d step = Log(rotations[j - 1].transpose() * rotations[j]);
      StepSums& s = steps[masks[j]];
      s.sum_sq += step.cwiseProduct(step);
      ++s.pairs;
    }
  }
  const Eigen::Vector3d full = InverseInertiaDiagonal(shape_mm, all);
  const StepSums& full_steps = steps[all];
  std::vector<VisibleSet> sets;
  for (const auto& [mask, frames_of_set] : count) {
    VisibleSet v;
    for (size_t i = 0; i < markers.size(); ++i) {
      if (Uses(mask, i)) v.markers.push_back(markers[i]);
    }
    v.frames = frames_of_set;
    const Eigen::Vector3d own = InverseInertiaDiagonal(shape_mm, mask);
    const StepSums& s = steps[mask];
    v.measured_pairs = s.pairs;
    const bool measurable =
        s.pairs >= VisibleSet::kMinGainPairs && full_steps.pairs >= VisibleSet::kMinGainPairs;
    for (int a = 0; a < 3; ++a) {
      v.predicted_gain[size_t(a)] = std::sqrt(own(a) / full(a));
      const double full_ms = full_steps.sum_sq(a) / double(full_steps.pairs);
      v.measured_gain[size_t(a)] =
          measurable && full_ms > 0 ? std::sqrt(s.sum_sq(a) / double(s.pairs) / full_ms) : kNan;
    }
    if (mask == all) {
      v.predicted_gain = {1, 1, 1};
      if (measurable) v.measured_gain = {1, 1, 1};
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

Eigen::Vector3d OrientationNoiseInflation(const std::vector<VisibleSet>& sets) {
  int64_t total = 0;
  for (const VisibleSet& s : sets) total += s.frames;
  Eigen::Vector3d variance = Eigen::Vector3d::Zero();
  for (const VisibleSet& s : sets) {
    const double share = total ? double(s.frames) / double(total) : 0;
    for (size_t a = 0; a < 3; ++a) {
      const double g = std::isfinite(s.measured_gain[a]) ? s.measured_gain[a] : s.predicted_gain[a];
      variance(Eigen::Index(a)) += share * g * g;
    }
  }
  return variance.cwiseSqrt();
}

std::optional<std::string> VisibleSetWarning(const std::string& body,
                                             const std::vector<VisibleSet>& sets) {
  if (sets.size() < 2) return std::nullopt;
  const Eigen::Vector3d inflation = OrientationNoiseInflation(sets);
  Eigen::Index axis = 0;
  if (inflation.maxCoeff(&axis) <= kInflationWarning) return std::nullopt;
  const char* names[] = {"x", "y", "z"};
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
    const bool m = std::isfinite(s.measured_gain[size_t(axis)]);
    const double g = m ? s.measured_gain[size_t(axis)] : s.predicted_gain[size_t(axis)];
    if (g > worst_gain) {
      worst_gain = g;
      worst_count = s.markers.size();
      measured = m;
      worst.clear();
      for (const std::string& name : s.markers) worst += (worst.empty() ? "" : ",") + name;
    }
  }
  const std::string share = Fmt("%.1f", 100.0 * double(partial) / double(total));
  return body + ": " + std::to_string(partial) + " frames (" + share +
         " %) are fitted with fewer than its " + std::to_string(all) + " markers; with only " +
         worst + " the orientation about " + names[axis] + " is " + Fmt("%.2g", worst_gain) +
         " times as noisy as with all (" + (measured ? "measured" : "predicted from the shape") +
         "), which raises " + body + ".r" + names[axis] + "'s white noise by about " +
         Fmt("%.0f", 100 * (inflation(axis) - 1)) +
         " %. bodies[].visible_sets in --json lists every set; --body-min-markers " +
         std::to_string(worst_count + 1) + " makes frames with fewer markers gaps instead";
}

}  // namespace mocapnoise::body
