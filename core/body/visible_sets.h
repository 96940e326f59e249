#pragma once
// The marker sets a body's frames were fitted with, and how much noisier a smaller set makes
// the orientation (internal to core/body; docs/method.md §14.4).

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocapnoise/body.h"

namespace mocapnoise::body {

// One VisibleSet per distinct mask in `masks` (the fitted frames' marker masks; `frames` their
// frame indices, ascending; `rotations` and `origins_mm` their poses), all markers (`all`)
// first, then by frame count. A set whose frames never meet consecutively has measured gains
// NaN.
std::vector<VisibleSet> DescribeVisibleSets(std::span<const Eigen::Vector3d> shape_mm,
                                            const std::vector<std::string>& markers, uint64_t all,
                                            std::span<const uint64_t> masks,
                                            std::span<const size_t> frames,
                                            std::span<const Eigen::Matrix3d> rotations,
                                            std::span<const Eigen::Vector3d> origins_mm);

// A warning when the frames fitted with fewer markers raise the white noise of some channel
// (rx .. tz) by more than 5 %, naming the worst set, its share and gain, the other channels
// above it, and --body-min-markers; nullopt otherwise.
std::optional<std::string> VisibleSetWarning(const std::string& body,
                                             const std::vector<VisibleSet>& sets);

// A warning when at least 1 % of the fitted frames use a set of k markers whose fit_rms level,
// sigma sqrt((3k - 6) / k) for white marker noise sigma (docs/method.md §14.1), differs from
// that of all n markers by more than 5 %: NAME.fit_rms then steps between levels with the
// visibility, and its deviations take the steps for noise. Names the largest such set.
std::optional<std::string> FitRmsLevelWarning(const std::string& body,
                                              const std::vector<VisibleSet>& sets);

}  // namespace mocapnoise::body
