#pragma once
// Is the recording static? Noise analysis assumes markers at rest: per marker, how far it
// moved (start to end), how fast it drifted and how far it strayed from where it mostly was,
// from medians of 0.1 s blocks so that single-frame spikes do not count as motion
// (docs/method.md §10). The same for every rigid body's orientation (its NAME.rx|ry|rz in
// mrad) and origin (NAME.tx|ty|tz in mm). A recording whose markers or bodies move more than
// the limits is flagged.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise {

struct StaticCheckOptions {
  // Default 5 mm: optical mocap noise on a marker at rest is 0.01-0.5 mm (SD) and drift over
  // an hour below 1 mm, and 0.1 s block medians shrink the noise further, so 5 mm is about
  // ten times what noise and drift produce, and far below what a moving subject does.
  double limit_mm = 5.0;
  // Default 20 mrad (1.1 deg) for a body's orientation: rotation noise of a tracked body at rest
  // is 0.01-1 mrad (SD) and 0.1 s block medians shrink it, so 20 mrad is about ten times what
  // noise produces, while a turn by hand is hundreds of mrad. A body's origin uses limit_mm.
  double limit_mrad = 20.0;
  // Motion is expected (a calibration wand, a sway study): the verdict is still computed
  // but not treated as a problem (no warning; watch-dir and submit --wait file the result).
  bool allow_motion = false;

  bool IsValid(std::string* error) const;
};

enum class StaticVerdict { kStatic, kNotStatic, kNotChecked };
std::string_view StaticVerdictName(StaticVerdict v);  // "static", "not_static", "not_checked"

struct MarkerMotion {
  std::string label;
  int64_t valid = 0;           // valid frames
  double displacement_mm = 0;  // first 0.1 s block median to last
  double drift_mm_per_s = 0;   // least-squares slope of the block medians (magnitude)
  double excursion_mm = 0;     // largest block median distance from the marker's median
};

// A rigid body's pose channels (NAME.rx|ry|rz, mrad; NAME.tx|ty|tz, mm, when present), from
// the same 0.1 s block medians as a marker's figures.
struct BodyStillness {
  std::string name;
  int64_t valid = 0;             // frames with a pose
  double displacement_mrad = 0;  // orientation, first block median to last
  double drift_mrad_per_s = 0;
  double excursion_mrad = 0;   // largest block median distance from the median orientation
  double origin_moved_mm = 0;  // the origin's max(displacement, excursion); 0 without tx|ty|tz
  // Where it moved: the file's frame numbers from the first to the last 0.1 s block more than
  // half a limit (orientation or origin) from the body's median pose; 0, 0 when no block is.
  int64_t moved_from_frame = 0, moved_to_frame = 0;
};

struct StaticCheck {
  StaticVerdict verdict = StaticVerdict::kNotChecked;
  std::string reason;  // why not checked; or what moved
  double limit_mm = 0;
  double limit_mrad = 0;
  bool allow_motion = false;
  double max_displacement_mm = 0;  // max over markers of max(displacement, excursion)
  std::string worst_marker;
  std::vector<MarkerMotion> markers;
  double max_rotation_mrad = 0;  // max over bodies of max(displacement, excursion)
  std::string worst_body;
  std::vector<BodyStillness> bodies;
};

// Millimetres per `unit` for length units (mm, cm, m, in); 0 for anything else.
double MillimetresPer(std::string_view unit);

// One marker's frames, fed in order, into the figures CheckStatic uses (TrackStillness: 0.1 s
// block medians of the valid positions); a reader feeds it while decoding. The same figures,
// bit for bit, as CheckStatic computes from the whole track.
class StillnessBuilder {
 public:
  explicit StillnessBuilder(double rate_hz);
  // Room for the blocks of `frames` frames (as many as the caller holds and will feed), so that
  // the per-block figures are not grown and copied block by block (a 9 h track has 324 000).
  void ReserveFrames(size_t frames);
  void Add(bool valid, double x, double y, double z) {
    if (valid) {
      block_axis_[0].push_back(x);
      block_axis_[1].push_back(y);
      block_axis_[2].push_back(z);
    }
    ++frame_;
    if (++in_block_ == block_) EndBlock();
  }
  TrackStillness Finish();  // after the last frame
  // After Finish: each block's median and its first and last frame index (blocks with a valid
  // frame only).
  const std::vector<std::array<double, 3>>& BlockMedians() const { return medians_; }
  const std::vector<std::array<size_t, 2>>& BlockSpans() const { return frames_; }

 private:
  void EndBlock();

  size_t block_ = 1;  // frames per block
  double rate_hz_ = 0;
  size_t frame_ = 0;     // frames fed so far
  size_t in_block_ = 0;  // of them in the open block
  int64_t valid_ = 0;
  std::array<std::vector<double>, 3> block_axis_;  // the open block's valid coordinates
  std::vector<double> t_s_;                        // block centres
  std::vector<std::array<double, 3>> medians_;
  std::vector<std::array<size_t, 2>> frames_;
};

// Position markers (markers whose unit is a length) and rigid bodies: every column group
// NAME.rx, NAME.ry, NAME.rz in mrad (what --body and the 6DOF readers add), with NAME.tx|ty|tz
// in mm when present. Other columns and model outputs are not checked. Markers and bodies with
// fewer than two valid blocks are left out.
StaticCheck CheckStatic(const Recording& recording, const StaticCheckOptions& options);

}  // namespace mocapnoise
