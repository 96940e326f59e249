#pragma once
// The static check of rigid bodies (internal to core/analysis): the figures of each body's
// pose channels, as CheckStatic's of a marker (static_check.h).

#include <vector>

#include "mocapnoise/recording.h"
#include "mocapnoise/static_check.h"

namespace mocapnoise::analysis {

// Every column group NAME.rx|ry|rz in mrad (NAME.tx|ty|tz in mm beside it when present) with
// two valid 0.1 s blocks, in column order.
std::vector<BodyStillness> BodiesStillness(const Recording& recording,
                                           const StaticCheckOptions& options);

}  // namespace mocapnoise::analysis
