// Vicon Nexus CSV export, "Trajectories" section (docs/c3d-format.md §9): a section name, the rate,
// Subject:Marker names, a "Frame,Sub Frame,X,Y,Z..." row, an optional units row, then one row
// per frame up to a blank line.

#include <algorithm>
#include <cmath>
#include <optional>

#include "io/csv_dialects.h"
#include "io/text_tracks.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"

namespace mocapnoise::io_internal {
namespace {

// Where the markers' columns are and where the frame rows start.
struct ViconLayout {
  std::vector<size_t> first_column;  // of each marker's X; Y and Z follow
  size_t fields = 0;                 // per row, as in the component row
  size_t first_row = 0;              // index of the first frame row
};

std::string StripSubject(std::string_view label) {
  size_t colon = label.rfind(':');
  return std::string(colon == std::string_view::npos ? label : label.substr(colon + 1));
}

// Reads the rate, marker names and units above the frame rows into `rec`.
ViconLayout ReadViconHeader(const std::vector<std::string_view>& lines, size_t component_row,
                            const std::string& name, const ReadOptions& options, Recording& rec) {
  if (component_row < 3) {
    throw InputError(name, FilePosition::Line(component_row + 1),
                     "a section name, a rate line and a marker-name row above the "
                     "'Frame,Sub Frame,X,Y,Z' row",
                     "only " + std::to_string(component_row) + " line(s)");
  }
  std::string_view rate_line = lines[component_row - 2];
  auto rate = ParseNumber(SplitFields(rate_line, ',')[0]);
  if (!rate) {
    throw InputError(name, FilePosition::Line(component_row - 1, 1), "the section rate in Hz",
                     Quote(rate_line));
  }
  rec.rate_hz = options.rate_hz.value_or(*rate);
  CheckRate(name, rec.rate_hz, FilePosition::Line(component_row - 1, 1));

  ViconLayout layout;
  std::vector<std::string_view> names = SplitFields(lines[component_row - 1], ',');
  std::vector<std::string_view> comps = SplitFields(lines[component_row], ',');
  // Marker columns: a name at column c, with X,Y,Z at c, c+1, c+2 of the component row.
  for (size_t c = 2; c < names.size(); ++c) {
    std::string_view label = Trim(names[c]);
    if (label.empty()) continue;
    if (c + 2 >= comps.size() || Trim(comps[c]) != "X" || Trim(comps[c + 1]) != "Y" ||
        Trim(comps[c + 2]) != "Z") {
      throw InputError(
          name, FilePosition::Line(component_row + 1, ColumnOfField(lines[component_row], ',', c)),
          "X,Y,Z under marker " + Quote(label),
          c < comps.size() ? Quote(comps[c]) : "the end of the row");
    }
    rec.markers.push_back(EmptyTrack(StripSubject(label)));
    layout.first_column.push_back(c);
  }
  if (rec.markers.empty()) {
    throw InputError(name, FilePosition::Line(component_row), "marker names (Subject:Marker)",
                     "none");
  }
  layout.fields = comps.size();
  layout.first_row = component_row + 1;
  if (layout.first_row < lines.size()) {
    auto units = SplitFields(lines[layout.first_row], ',');
    if (units.size() > 2 && !Trim(units[2]).empty() && !ParseNumber(units[2])) {
      rec.unit = std::string(Trim(units[2]));
      ++layout.first_row;
    }
  }
  return layout;
}

// Reads frame rows up to a blank line; missing frame numbers become gap frames. Returns the
// index of the row it stopped at.
size_t ReadViconRows(const std::vector<std::string_view>& lines, const ViconLayout& layout,
                     const std::string& name, const ReadOptions& options, Recording& rec) {
  std::optional<int64_t> previous_frame;
  size_t row = layout.first_row;
  for (; row < lines.size(); ++row) {
    std::string_view line = lines[row];
    if (IsBlank(line, ',')) break;  // end of the Trajectories section
    auto fields = SplitFields(line, ',');
    if (fields.size() != layout.fields) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(layout.fields) + " comma-separated fields",
                       std::to_string(fields.size()));
    }
    auto frame = ParseNumber(fields[0]);
    if (!frame || *frame != std::floor(*frame)) {
      throw InputError(name, FilePosition::Line(row + 1, 1), "an integer frame number",
                       Quote(fields[0]));
    }
    int64_t f = int64_t(*frame);
    if (!previous_frame) {
      rec.first_frame_number = uint64_t(std::max<int64_t>(f, 0));
    } else if (f <= *previous_frame) {
      throw InputError(
          name, FilePosition::Line(row + 1, 1),
          "frame numbers that increase (previous " + std::to_string(*previous_frame) + ")",
          std::to_string(f));
    } else if (f > *previous_frame + 1) {
      uint64_t missing = uint64_t(f - *previous_frame - 1);
      if (rec.frames + missing > options.max_frames) {
        throw InputError(name, FilePosition::Line(row + 1, 1), "a frame-number jump that fits",
                         std::to_string(f));
      }
      AppendGapFrames(rec.markers, missing);
      rec.frames += missing;
      rec.warnings.push_back(std::to_string(missing) + " missing frame row(s) before line " +
                             std::to_string(row + 1) + " are gaps");
    }
    previous_frame = f;
    for (size_t k = 0; k < rec.markers.size(); ++k) {
      size_t c = layout.first_column[k];
      AppendSample(rec.markers[k], Cell(name, line, ',', fields, c, row + 1),
                   Cell(name, line, ',', fields, c + 1, row + 1),
                   Cell(name, line, ',', fields, c + 2, row + 1));
    }
    if (++rec.frames > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " frames", "more");
    }
  }
  return row;
}

}  // namespace

Recording ReadViconCsv(const std::vector<std::string_view>& lines, size_t component_row,
                       const std::string& name, const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = RecordingFormat::kCsv;
  const ViconLayout layout = ReadViconHeader(lines, component_row, name, options, rec);
  const size_t end_row = ReadViconRows(lines, layout, name, options, rec);
  if (rec.frames == 0) {
    throw InputError(name, FilePosition::Line(end_row + 1), "at least one data row", "none");
  }
  return rec;
}

}  // namespace mocapnoise::io_internal
