#pragma once
// The lossless on-disk form of frames received by StreamSamples: a little-endian file
//   "MNFRAMES" | u32 version=1 | f64 rate_hz | u32 markers | per marker: u32 length, name bytes
//   | u64 frames | frames x markers x {x,y,z} f64 (mm; NaN = occluded)
// C3D would round float64 samples to float32 (about 6e-5 mm at 1 m), which changes the noise
// being measured; this keeps every bit the client sent.

#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise::server {

// Writes and fsyncs `path`. Throws std::runtime_error.
void WriteFramesFile(const std::string& path, const std::vector<std::string>& markers,
                     double rate_hz, const std::vector<double>& positions_mm, uint64_t frames);

// Frame-major positions (per frame, per marker, x, y, z in mm) as a Recording; a sample is
// valid when all three coordinates are finite.
Recording FramesToRecording(const std::vector<std::string>& markers, double rate_hz,
                            const double* positions_mm, uint64_t frames);

// Throws InputError naming the byte offset when the file is not what WriteFramesFile wrote.
Recording ReadFramesFile(const std::string& path);

}  // namespace mocapnoise::server
