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

}  // namespace mocapnoise::io_internal
