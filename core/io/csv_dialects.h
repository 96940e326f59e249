#pragma once
// The two CSV dialects ReadCsv chooses between (internal to core/io). Layouts: docs/c3d-format.md
// §9.

#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/io.h"

namespace mocapnoise::io_internal {

// Vicon Nexus export: `component_row` is the index of the "Frame,Sub Frame,X,Y,Z..." row of
// the Trajectories section.
Recording ReadViconCsv(const std::vector<std::string_view>& lines, size_t component_row,
                       const std::string& name, const ReadOptions& options);

// Plain numeric columns with an optional header row.
Recording ReadPlainCsv(const std::vector<std::string_view>& lines, const std::string& name,
                       const ReadOptions& options);

}  // namespace mocapnoise::io_internal
