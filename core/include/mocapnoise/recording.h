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
// same length as Recording::frames.
struct MarkerTrack {
  std::string label;
  std::vector<double> x, y, z;
  std::vector<uint8_t> flags;
  std::vector<float> residual;  // C3D only (in unit); empty for text formats
  // Unit of the coordinates when it is not Recording::unit (C3D model outputs included on
  // request: POINT:ANGLE_UNITS, ...); empty = Recording::unit.
  std::string unit;

  bool valid(size_t frame) const { return (flags[frame] & kSampleValid) != 0; }
};

struct SignalColumn {
  std::string name;
  std::vector<double> values;
  std::string unit;  // from the header (gyro_x_dps: deg/s) or --unit; empty = unknown
  // Smallest non-zero step between the values as the file holds them (before any
  // resampling): the resolution of quantised data; 0 = unknown.
  double resolution = 0;
};

// A channel the reader found and left out, with the reason (C3D model outputs by default).
struct SkippedChannel {
  std::string name;
  std::string unit;
  std::string reason;
};

// What the time column of a text file said about the sampling (time_column.h).
struct SampleTiming {
  std::string column;  // header of the time column
  std::string unit;    // of that column: s, ms, us or frames
  int64_t intervals = 0;
  double median_interval_s = 0, mean_interval_s = 0, min_interval_s = 0, max_interval_s = 0;
  int64_t off_grid = 0;                // intervals that are no whole multiple of the median (10 %)
  int64_t long_intervals = 0;          // intervals over 5 median intervals
  int64_t missing_samples = 0;         // grid points without a sample (regular data: gaps)
  std::optional<double> resampled_hz;  // set when --resample put the data on a grid
  std::string method;                  // how the samples were placed on the grid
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
  std::vector<SkippedChannel> skipped;
  // Quantisation step of marker coordinates in `unit`: stated by the file (C3D int16:
  // |POINT:SCALE|, resolution_stated) or the smallest step of the values as read (text files);
  // 0 = unknown (the Hampel floor then comes from the channel's smallest step).
  double resolution = 0;
  bool resolution_stated = false;
  std::optional<SampleTiming> timing;  // things a person should know (scale mismatch, ...)
};

}  // namespace mocapnoise
