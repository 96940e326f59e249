#pragma once
// The channels stage: named 1-D series from a recording ("M1.x", "dist(M1,M2)", a column).

#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise {

// Every channel of a recording, in order: each marker's x, y, z, the distance of a marker
// pair when there are exactly two markers, then the plain columns.
std::vector<std::string> DefaultChannels(const Recording& recording);

// The channels a request names (empty: DefaultChannels); a marker label alone means its
// three axes. Names are not checked here (ExtractChannel does).
std::vector<std::string> ResolveChannels(const Recording& recording,
                                         const std::vector<std::string>& requested);

// Which of the markers `labels` (in file order) the channels `requested` need (empty: all):
// "LABEL", "LABEL.x|y|z" and both markers of "dist(A,B)"; both markers of a two-marker
// recording, whose pair statistics the analysis reports. A reader decodes only these.
std::vector<bool> MarkersNeeded(const std::vector<std::string>& labels,
                                const std::vector<std::string>& requested);

// Extracts one named channel, with room for one more element at its end; throws InputError
// naming the recording when it does not exist.
std::vector<double> ExtractChannel(const Recording& recording, const std::string& name);

}  // namespace mocapnoise
