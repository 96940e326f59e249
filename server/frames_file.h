#pragma once
// The lossless on-disk form of frames received by StreamSamples: a little-endian file
//   "MNFRAMES" | u32 version | f64 rate_hz | u32 markers | per marker: u32 length, name bytes
//   | u64 frames | (version 4: f64 resolution_mm | u32 resolution kind, FramesResolution)
//   | (versions 2-4: zero bytes up to a multiple of 4096) | positions
// Positions are frames x markers x {x,y,z} in mm (NaN = occluded), frame-major:
//   versions 1, 2: all as f64;
//   versions 3, 4: segments, each a 4096-byte segment head ("MNSEGMNT" | u32 value bytes, 4 or 8 |
//   u32 0 | u64 frames | zeros) and then its frames' values as f32 (4) or f64 (8).
// A segment is f32 when every one of its values is a float32 bit for bit (C3D markers are), so
// such a stream takes half the disk; any other value keeps its segment f64, so every bit the
// client sent comes back (C3D would round float64 samples to float32, about 6e-5 mm at 1 m,
// which changes the noise being measured). Heads of 4 KiB keep the positions O_DIRECT-aligned.
// Versions 1 to 3 are still read (without a resolution: 0, each channel's own smallest step).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise::server {

constexpr uint64_t kFramesFileAlignBytes = 4096;  // the head and each segment head

// The quantisation step a stream's Recording gets (StreamHeader.resolution_mm): none (each
// channel's own smallest step), a value as a text file gives, a value the source states (C3D
// int16 scale), or the smallest step over all the positions (rows of text).
struct FramesResolution {
  enum class Kind : uint32_t { kNone = 0, kValue = 1, kStated = 2, kFromValues = 3 };
  Kind kind = Kind::kNone;
  double mm = 0;  // kValue, kStated
};

// The version-4 head for `frames` frames; *frames_offset receives the byte offset of the u64
// frame count, to patch once the count is known.
std::string FramesFileHead(const std::vector<std::string>& markers, double rate_hz, uint64_t frames,
                           uint64_t* frames_offset, FramesResolution resolution = {});

// Whether each of the `n` values is exactly a float32 (the bits survive double -> float ->
// double; NaN with a payload float32 cannot hold does not).
bool AllExactFloat(const double* values, size_t n);

// A version-3 segment of `frames` frames of `values_per_frame` values at `values` (float32
// when f32, else doubles): its head, then the values. `emit(bytes, n)` is called with the
// pieces in order and returns 0 or an errno, which stops the writing and is returned.
int EmitSegment(const void* values, bool f32, uint64_t frames, size_t values_per_frame,
                const std::function<int(const char*, size_t)>& emit);

// Tracks of `frames` frames for `markers`, for FillFrames to fill.
Recording SizedRecording(const std::vector<std::string>& markers, double rate_hz, uint64_t frames);
// Frames [first, first + n) of `rec` from frame-major values, markers x {x,y,z} (mm; float32
// ones widen exactly). A sample is valid when all three coordinates are finite.
void FillFrames(Recording& rec, uint64_t first, uint64_t n, const float* values);
void FillFrames(Recording& rec, uint64_t first, uint64_t n, const double* values);

// Throws InputError naming the byte offset when the file is not what the stream wrote.
Recording ReadFramesFile(const std::string& path);

}  // namespace mocapnoise::server
