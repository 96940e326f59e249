#pragma once
// A recording as the readers deliver it: markers x frames x {x, y, z} with a validity mask,
// or a single 1-D series (the frequency-stability text layout).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace mocapnoise {

// Per-sample flags of a marker track.
enum SampleFlag : uint8_t {
  kSampleValid = 1,     // coordinates are a measurement (not occluded, finite)
  kSampleModelled = 2,  // C3D residual 0: interpolated, filtered or model output
};

// One marker's trajectory. Coordinates are in Recording::unit; an invalid sample holds NaN
// in all three axes and has kSampleValid cleared. Invariant: x, y, z and flags have the
// same length as Recording::frames, or are all empty for a marker the reader was asked not
// to decode (ReadOptions::channels).
struct MarkerTrack {
  std::string label;
  std::vector<double> x, y, z;
  std::vector<uint8_t> flags;
  std::vector<float> residual;  // C3D only (in unit); empty for text formats

  bool valid(size_t frame) const { return (flags[frame] & kSampleValid) != 0; }
};

struct SignalColumn {
  std::string name;
  std::vector<double> values;
};

enum class C3dProcessor { kIntel, kDec, kMips };
enum class C3dStorage { kInt16, kFloat };

// What the C3D reader found besides the trajectories (for `mocapnoise inspect`).
struct C3dInfo {
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dStorage storage = C3dStorage::kFloat;
  int parameter_block = 2;
  int data_start_block = 0;
  uint32_t header_first_frame = 0;
  uint32_t header_last_frame = 0;
  double header_scale = 0;  // signed, as stored in header words 7-8
  double point_scale = 0;   // POINT:SCALE (signed); magnitude used for int16 data
  int analog_channels = 0;
  int analog_samples_per_frame = 0;  // per channel per 3D frame
  double analog_rate_hz = 0;
  uint32_t modelled_samples = 0;  // valid samples with residual 0
  uint32_t invalid_samples = 0;
};

struct Recording {
  std::string path;
  // "c3d", "csv", "trc", "series" (files); "frames" (a stream stored by the server), "stream"
  // (a running estimate's snapshot of an open stream).
  std::string format;
  double rate_hz = 0;  // sample rate of the frames (1/tau0)
  std::string unit = "mm";
  size_t frames = 0;
  uint64_t first_frame_number = 1;  // as the file numbers its first stored frame
  std::vector<MarkerTrack> markers;

  // 1-D signals that are not marker axes: the single column of a series file (named
  // "series") or plain CSV columns that do not form NAME.x/.y/.z triples. NaN marks a gap.
  std::vector<SignalColumn> columns;

  std::optional<C3dInfo> c3d;
  std::vector<std::string> warnings;  // things a person should know (scale mismatch, ...)
};

}  // namespace mocapnoise
