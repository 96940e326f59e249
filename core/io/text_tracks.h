#pragma once
// Marker tracks grown one row at a time by the text readers (internal to core/io).

#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise::io_internal {

MarkerTrack EmptyTrack(std::string label);

// Appends one sample; it is valid only when all three coordinates are present and finite
// (otherwise NaN with kSampleValid cleared, the Recording invariant).
void AppendSample(MarkerTrack& m, std::optional<double> x, std::optional<double> y,
                  std::optional<double> z);

// Appends `count` invalid samples to every track (missing rows in a numbered file).
void AppendGapFrames(std::vector<MarkerTrack>& markers, size_t count);

// Sample i of every track moved to grid point grid_index[i] of `grid_points`; the other grid
// points are gaps (regular times with missing samples).
void SpreadTracksOntoGrid(std::vector<MarkerTrack>& markers, const std::vector<int64_t>& grid_index,
                          int64_t grid_points);

// Every track put on the grid t_s[0] + i / rate_hz by ResampleOntoGrid (time_column.h); a
// resampled sample is valid where all three coordinates are.
void ResampleTracks(std::vector<MarkerTrack>& markers, const std::vector<double>& t_s,
                    double rate_hz, double max_gap_s);

}  // namespace mocapnoise::io_internal
