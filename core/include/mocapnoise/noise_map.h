#pragma once
// How the noise varies across the capture volume (docs/method.md §15): for many static markers
// (of one recording, or of recordings made at different places), the ADEV at chosen taus and
// the fitted white and random-walk levels against each marker's mean position; the spread and
// the worst place.

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/recording.h"

namespace mocapnoise {

// One marker at one place.
struct NoiseMapPlace {
  std::string label;   // the marker's label; "FILE:LABEL" when the map has several recordings
  std::string source;  // the recording's path
  std::array<double, 3> mean_mm{};  // mean of the valid positions, lab frame
  int64_t valid = 0;                // valid frames
  // Per tau of NoiseMap::taus_s: the deviation of each axis (mm) and their RMS over the three
  // axes, sqrt((AVAR_x + AVAR_y + AVAR_z) / 3), the figure the map orders places by.
  std::vector<std::array<double, 3>> adev_axes_mm;
  std::vector<double> adev_mm;
  // Fitted h_0 (mm^2 s) and h_-2 (mm^2/s), the mean over the three axes; absent without a fit
  // or when an axis's fit was unusable.
  std::optional<double> h_0, h_m2;
};

// The spread of one figure over the places.
struct NoiseMapSpread {
  double min = 0, median = 0, max = 0;
  double ratio = 0;  // max / min; 0 when min is 0 (no ratio: print and store none)
  size_t worst = 0;  // index into NoiseMap::places of the largest
  size_t best = 0;
};

struct NoiseMap {
  std::vector<double> taus_s;         // as the estimator evaluated them (whole frames)
  std::vector<NoiseMapPlace> places;  // in recording, then marker order
  std::vector<NoiseMapSpread> adev;   // per tau
  std::optional<NoiseMapSpread> h_0, h_m2;
  std::string estimator;  // the estimator of the deviations ("oadev", ...)
  // The deviations' unit (adev_mm, adev_axes_mm, adev spreads): mm, or mm·s for TDEV.
  std::string unit = "mm";
  std::vector<std::string> warnings;
  // Per recording (in order): its path and static check, as Analyze gives it.
  std::vector<std::pair<std::string, StaticCheck>> static_checks;
  // Why the map is not complete (what --strict fails on, as analyze's): markers left out
  // (no valid frame, an axis without a deviation at some tau) and skipped channels.
  std::vector<std::string> incomplete;
  // Camera positions (mm, lab frame) when the caller has them: drawn on the plan views.
  std::vector<std::array<double, 3>> cameras_mm;
};

// Analyses every marker of every recording with `spec` (its channels and bodies are replaced:
// every marker's x, y and z; its taus by taus_s, which must be positive; the first estimator
// gives the deviations) and maps them. Markers with no valid frame, or whose axes give no
// deviation at a tau, are left out with a warning. Throws SpecError for no recordings or
// taus, InputError when fewer than 2 places remain, and what Analyze throws.
NoiseMap MapNoise(const std::vector<Recording>& recordings, const AnalysisSpec& spec,
                  const std::vector<double>& taus_s, ProgressSink& sink);

// The spread of values (at least one; worst the largest).
NoiseMapSpread SpreadOf(const std::vector<double>& values);

}  // namespace mocapnoise
