// ReadCsv: picks the CSV dialect (Vicon Nexus "Trajectories" export or plain columns).

#include <optional>

#include "io/csv_dialects.h"
#include "io/text_util.h"
#include "mocapnoise/io.h"

namespace mocapnoise {

using namespace io_internal;

namespace {

// The Trajectories section of a Nexus export: the "Frame,Sub Frame" row after a line that
// names the section, else the first such row anywhere.
std::optional<size_t> FindViconComponentRow(const std::vector<std::string_view>& lines) {
  for (size_t i = 0; i < lines.size(); ++i) {
    if (StartsWithNoCase(Trim(lines[i]), "Trajectories")) {
      for (size_t j = i + 1; j < lines.size() && j < i + 6; ++j) {
        if (StartsWithNoCase(lines[j], "Frame,")) return j;
      }
    }
  }
  for (size_t i = 0; i < lines.size(); ++i) {
    if (StartsWithNoCase(lines[i], "Frame,Sub Frame")) return i;
  }
  return std::nullopt;
}

}  // namespace

Recording ReadCsv(std::string_view text, const std::string& name, const ReadOptions& options) {
  auto lines = SplitLines(text);
  if (auto component_row = FindViconComponentRow(lines)) {
    return ReadViconCsv(lines, *component_row, name, options);
  }
  return ReadPlainCsv(lines, name, options);
}

}  // namespace mocapnoise
