#pragma once
// Rigid bodies (docs/method.md §14): per frame the least-squares rotation R_k and translation
// t_k that map a body's reference shape onto its measured markers, and from them the channels
// NAME.rx|ry|rz (orientation noise, mrad), NAME.tx|ty|tz (origin, mm) and NAME.fit_rms (mm).

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise {

// A body: >= 3 distinct marker labels of one recording.
struct BodyDefinition {
  std::string name;
  std::vector<std::string> markers;
  // Frames with fewer valid markers are gaps (--body-min-markers; 3 to markers.size()). Fewer
  // markers fit a noisier orientation where their shape is thin (VisibleSet); a higher minimum
  // trades those frames for gaps.
  size_t min_markers = 3;
};

// "NAME=M1,M2,M3[,...]" (spaces around names ignored). Throws SpecError quoting the text and
// saying what is wrong: no '=', an empty or unusable name, fewer than 3 markers, a duplicate.
BodyDefinition ParseBodyDefinition(const std::string& text);

// A body's seven channels, in this order: NAME.rx, .ry, .rz, .tx, .ty, .tz, .fit_rms.
std::vector<std::string> BodyChannelNames(const std::string& body);

// The frames a body was fitted with one set of its markers, and how noisy their orientation is
// against the frames fitted with all markers (docs/method.md §14.4).
struct VisibleSet {
  std::vector<std::string> markers;  // the markers fitted, in definition order
  int64_t frames = 0;
  // Per body axis x, y, z: the rotation noise white marker noise gives this set over the noise
  // it gives all markers, sqrt of the diagonal of (sum_i |s_i|^2 I - s_i s_i^T)^-1 (s_i about
  // the set's centroid; small angles, isotropic noise). 1 for all markers.
  std::array<double, 3> predicted_gain{};
  // Measured: RMS of the step Log(R_k^T R_k+1) between consecutive frames both fitted with this
  // set, over that of consecutive frames fitted with all markers. NaN with fewer than
  // kMinGainPairs such pairs of either kind.
  std::array<double, 3> measured_gain{};
  // The same for the origin (NAME.tx|ty|tz): the fit moves the centroid of the set, so the
  // origin (the centroid of all markers) also carries the rotation noise times the set's
  // offset c: sigma^2 (I / n_S + [c]x J_S^-1 [c]x^T) over sigma^2 / n.
  std::array<double, 3> origin_predicted_gain{};
  std::array<double, 3> origin_measured_gain{};  // steps R_k^T (t_k+1 - t_k); NaN as above
  int64_t measured_pairs = 0;  // consecutive pairs of this set behind the measured gains

  static constexpr int64_t kMinGainPairs = 30;
};

// The rigid-body motion of one body over a recording. Frames with fewer than 3 valid markers
// (or whose valid markers are collinear) are gaps: NaN in every per-frame series.
struct BodyMotion {
  std::string name;
  std::vector<std::string> markers;
  // Reference shape, mm, per marker in definition order, in the body frame: centroid at the
  // origin, axes the shape's principal axes (x the largest spread, z the smallest; signs from
  // the third moments, z = x cross y).
  std::vector<std::array<double, 3>> shape_mm;
  // Mean rotation (lab from body, row-major) and mean origin (mm, lab frame).
  std::array<double, 9> mean_rotation{};
  std::array<double, 3> mean_origin_mm{};
  // phi_k = Log(Rbar^T R_k), rad, body frame (R_k = Rbar Exp(phi_k)).
  std::vector<double> rx_rad, ry_rad, rz_rad;
  // Rbar^T (t_k - tbar), mm: the origin's displacement on the mean body axes.
  std::vector<double> tx_mm, ty_mm, tz_mm;
  // RMS over the frame's valid markers of |R_k s_i + t_k - p_i|, mm.
  std::vector<double> fit_rms_mm;
  // Root mean square of fit_rms_mm over the fitted frames: white marker noise sigma gives
  // sigma*sqrt((3n - 6)/n) (docs/method.md §14.1). NaN for a pose export (no markers).
  double overall_fit_rms_mm = std::numeric_limits<double>::quiet_NaN();
  int64_t fitted_frames = 0;     // frames with a fit
  int64_t partial_frames = 0;    // of those, frames with some marker missing
  int shape_iterations = 0;      // reference-shape refinements until it stopped changing
  size_t min_markers = 3;        // BodyDefinition::min_markers
  int64_t below_min_frames = 0;  // frames with 3 or more valid markers gapped by min_markers
  // Frames with 3 or more valid markers that lie on one line of the reference shape (the
  // rotation about it is undetermined): gaps, counted and warned about.
  int64_t collinear_frames = 0;
  // Every marker set fitted in some frame, all markers first, then by frames (most first).
  std::vector<VisibleSet> visible_sets;
  std::vector<std::string> warnings;
};

// The motion of `body` in `recording`. Throws InputError naming the recording and what is
// wrong: an unknown marker (with the known labels), a marker not in a length unit, a
// reference shape whose markers are collinear or coincide, fewer than 3 fitted frames.
BodyMotion FitRigidBody(const Recording& recording, const BodyDefinition& body);

// Appends each body's seven channels (BodyChannelNames) to recording.columns, with units
// mrad, mm and mm, and returns the motions with their per-frame series moved out (shape, mean
// pose, counts and warnings stay). Throws SpecError for a body name used twice or already a
// marker or column, and what FitRigidBody throws.
std::vector<BodyMotion> AddBodyChannels(Recording& recording,
                                        const std::vector<BodyDefinition>& bodies);

}  // namespace mocapnoise
