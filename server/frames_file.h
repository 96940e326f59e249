#pragma once
// The lossless on-disk form of frames received by StreamSamples: a little-endian file
//   "MNFRAMES" | u32 version | f64 rate_hz | u32 markers | per marker: u32 length, name bytes
//   | u64 frames | (version 2: zero bytes up to a multiple of 4096) |
//   frames x markers x {x,y,z} f64 (mm; NaN = occluded)
// Version 2 pads the head so the positions start on a 4 KiB boundary and can be written as
// they arrive with O_DIRECT; version 1 files (no padding) are still read.
// C3D would round float64 samples to float32 (about 6e-5 mm at 1 m), which changes the noise
// being measured; this keeps every bit the client sent.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise::server {

// The version-2 head for `frames` frames; *frames_offset receives the byte offset of the u64
// frame count, to patch once the count is known.
std::string FramesFileHead(const std::vector<std::string>& markers, double rate_hz, uint64_t frames,
                           uint64_t* frames_offset);

// Frames as a Recording; frame(f) points at frame f's markers x {x,y,z} (mm). A sample is
// valid when all three coordinates are finite.
Recording FramesToRecording(const std::vector<std::string>& markers, double rate_hz,
                            uint64_t frames, const std::function<const double*(uint64_t)>& frame);

// Throws InputError naming the byte offset when the file is not what WriteFramesFile wrote.
Recording ReadFramesFile(const std::string& path);

}  // namespace mocapnoise::server
