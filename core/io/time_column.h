#pragma once
// Time columns of text files (internal to core/io): which header is time, what its intervals
// are, and how samples are put on a regular grid.
//
// Recognised headers (case-insensitive): time, t, timestamp, elapsed with a unit from the
// header (t_s, time_ms, Time (s), timestamp_us; none = seconds), and frame, frame#, frames,
// index (frame numbers: times are frame / rate, so they need --rate).
//
// Regular: every interval is within 20 % of a whole multiple (>= 1) of the median interval.
// Each sample then sits at its grid point, the rate is the grid's (span / grid steps), and
// grid points without a sample are gaps. Anything else is irregular: refused with the
// interval statistics, or resampled onto a grid of `resample_hz` (ResampleOntoGrid).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/error.h"
#include "mocapnoise/recording.h"

namespace mocapnoise::io_internal {

struct TimeColumn {
  size_t index = 0;
  std::string unit;  // "s", "ms", "us", "ns" or "frames"
  double to_s = 1;   // seconds per column unit (frames: 0, the rate decides)
};

// The last header that names time, else the last that holds frame numbers.
std::optional<TimeColumn> FindTimeColumn(const std::vector<std::string>& headers);

struct GridPlacement {
  SampleTiming timing;
  bool regular = false;
  double rate_hz = 0;               // of the grid (regular only)
  std::vector<int64_t> grid_index;  // per sample (regular only)
  int64_t grid_points = 0;
};

// Interval statistics of strictly increasing times (seconds); for regular times also the
// grid. Throws InputError at `where` of `file` when the times do not increase.
GridPlacement PlaceOnGrid(const std::vector<double>& t_s, const std::string& file,
                          FilePosition where, const std::string& column);

// Puts `values` (one per time) on the grid t_s[0] + i / rate_hz: each cell of width 1/rate
// centred on a grid point holds the mean of its samples; runs of empty cells up to
// max_gap_s are bridged by linear interpolation between the neighbouring cells, longer runs
// stay gaps (NaN). NaN values count as absent.
std::vector<double> ResampleOntoGrid(const std::vector<double>& t_s,
                                     const std::vector<double>& values, double rate_hz,
                                     double max_gap_s);

// Number of grid points ResampleOntoGrid produces for these times.
int64_t ResampledPoints(const std::vector<double>& t_s, double rate_hz);

// What the time column of `file` (ending at `last`) makes of the samples, shared by the CSV
// and TRC readers: the --resample grid's size, refused past `max_frames` (a small file must
// not allocate a huge grid); the resampling recorded on `g.timing` with a warning; irregular
// times refused naming the column; a gappy regular grid refused past `max_frames`.
int64_t CheckedResampledPoints(const std::vector<double>& t_s, double resample_hz,
                               uint64_t max_frames, const std::string& file);
void NoteResampling(GridPlacement& g, const std::string& column, double resample_hz,
                    double max_gap_s, std::vector<std::string>& warnings);
[[noreturn]] void RefuseIrregularTimes(const GridPlacement& g, const std::string& column,
                                       const std::string& file, FilePosition last);
void CheckGridPoints(const GridPlacement& g, uint64_t max_frames, const std::string& file,
                     FilePosition last);

// "median 2.000 ms, mean 10.07 ms, min 0.001 ms, max 497.0 ms; 2860 over 5 medians, 31000 of
// 65066 off the grid" for messages.
std::string DescribeIntervals(const SampleTiming& timing);

}  // namespace mocapnoise::io_internal
