#pragma once
// Decoding the 3D points of a C3D data section straight into marker tracks (internal to
// core/io). The caller has checked that every frame lies inside the bytes; the loads here are
// unchecked and specialised per processor and storage.

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise::c3d {

struct FrameLayout {
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dStorage storage = C3dStorage::kFloat;
  uint64_t data_start = 0;   // byte offset of the first frame
  uint64_t frame_bytes = 0;  // one frame: points and analog samples
  uint64_t frames = 0;
  uint32_t points = 0;
  double scale = 0;       // |scale| applied to int16 coordinates and residuals
  bool residuals = true;  // false: the residual tracks stay empty (ReadOptions::residuals)
  double rate_hz = 0;     // of the frames: the static check's blocks (TrackStillness)
  // false: no axis is stored, and every decoded marker gets its stillness (deferred axes).
  bool store_axes = true;
  // done_with is told of at least this much of the data section at a time (but the last):
  // each call costs the file mapping a TLB flush, and a caller that empties the tracks at
  // each call (ReadOptions::keep_frames false) touches memory for this many bytes of frames.
  uint64_t done_bytes = uint64_t{8} << 20;
};

struct DecodeCounts {
  uint32_t modelled = 0;  // valid samples with residual 0
  uint32_t invalid = 0;
};

// Fills markers[p] for every p with want[p] != 0: flags, the axes whose AxisBit want[p]
// has, stillness when it leaves one out (with room for one more value), and residual with
// layout.residuals; appended, never zero-filled first. The other tracks stay empty.
// `done_with(offset, bytes)` is told when a range of the data section has been decoded and is
// not read again (may be empty).
DecodeCounts DecodePoints(std::span<const uint8_t> bytes, const FrameLayout& layout,
                          const std::vector<uint8_t>& want, std::vector<MarkerTrack>& markers,
                          const std::function<void(uint64_t, uint64_t)>& done_with);

// Frames [begin, end) of point `point`: the axes whose AxisBit is in `axes`, as DecodePoints
// stores them, into out[0..2] (x, y, z). The caller has checked end <= layout.frames.
void DecodeRange(std::span<const uint8_t> bytes, const FrameLayout& layout, uint32_t point,
                 uint64_t begin, uint64_t end, uint8_t axes, double* const out[3]);

}  // namespace mocapnoise::c3d
