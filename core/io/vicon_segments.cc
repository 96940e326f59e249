// Vicon Nexus CSV export, "Segments" section, or Vicon Tracker's "Objects" section in the same
// layout (docs/c3d-format.md §12.1): the section name, the rate, Subject:Segment names, "Frame,Sub
// Frame" then RX,RY,RZ,TX,TY,TZ per segment (RX..RZ the helical, axis-times-angle, rotation; TX..TZ
// the segment origin), a units row, then one row per frame up to a blank line.

#include <array>
#include <cmath>
#include <numbers>

#include "io/pose_columns.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/pose.h"

namespace mocapnoise::io_internal {
namespace {

constexpr const char* kComponents[] = {"RX", "RY", "RZ", "TX", "TY", "TZ"};

double Scale(std::string_view unit, bool angle) {
  if (angle) {
    if (unit == "deg") return std::numbers::pi / 180;
    if (unit == "rad") return 1;
    return 0;
  }
  if (unit == "mm") return 1;
  if (unit == "cm") return 10;
  if (unit == "m") return 1000;
  return 0;
}

// The scale of the units under RX, RY, RZ (angle) or TX, TY, TZ of the segment at field `c`:
// all three cells must name the same unit (issue 15: mixed cells were read from RX or TX alone).
double GroupScale(const std::string& name, const std::vector<std::string_view>& lines,
                  size_t units_row, const std::vector<std::string_view>& units, size_t c,
                  std::string_view label, bool angle) {
  std::string_view cell[3];
  for (size_t i = 0; i < 3; ++i) cell[i] = c + i < units.size() ? Trim(units[c + i]) : "";
  const double scale = Scale(cell[0], angle);
  if (scale != 0 && cell[1] == cell[0] && cell[2] == cell[0]) return scale;
  const std::string_view line = units_row < lines.size() ? lines[units_row] : "";
  throw InputError(name, FilePosition::Line(units_row + 1, ColumnOfField(line, ',', c)),
                   std::string("a units row with one ") +
                       (angle ? "angle unit, deg or rad, under RX, RY, RZ"
                              : "length unit, mm, cm or m, under TX, TY, TZ") +
                       " of segment " + Quote(label),
                   Quote(cell[0]) + ", " + Quote(cell[1]) + ", " + Quote(cell[2]) + " (fields " +
                       std::to_string(c + 1) + "-" + std::to_string(c + 3) + ")");
}

// Nexus leaves all six cells of a segment empty where it is not reconstructed (a gap); some of
// them empty is a damaged row, not a pose (issue 15 outside tester).
void CheckWholePose(const std::string& name, std::string_view line, size_t line_no,
                    const std::string& label, size_t column, const std::array<double, 6>& v) {
  std::string empty;
  size_t present = 0;
  for (size_t i = 0; i < 6; ++i) {
    if (!std::isnan(v[i])) {
      ++present;
      continue;
    }
    empty += std::string(empty.empty() ? "" : ", ") + kComponents[i];
  }
  if (present == 0 || present == 6) return;
  throw InputError(name, FilePosition::Line(line_no, ColumnOfField(line, ',', column)),
                   "RX,RY,RZ,TX,TY,TZ of segment " + Quote(label) +
                       " all numbers, or all empty for a frame without a pose (fields " +
                       std::to_string(column + 1) + "-" + std::to_string(column + 6) + ")",
                   "empty " + empty);
}

}  // namespace

void ReadViconSegments(const std::vector<std::string_view>& lines, size_t component_row,
                       const std::string& name, const ReadOptions& options, Recording& rec) {
  if (component_row < 3) {
    throw InputError(name, FilePosition::Line(component_row + 1),
                     "a section name, a rate line and a segment-name row above the Segments "
                     "'Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ' row",
                     "only " + std::to_string(component_row) + " line(s)");
  }
  const std::string_view rate_line = lines[component_row - 2];
  const auto rate = ParseNumber(SplitFields(rate_line, ',')[0]);
  if (!rate) {
    throw InputError(name, FilePosition::Line(component_row - 1, 1), "the section rate in Hz",
                     Quote(rate_line));
  }
  const std::vector<std::string_view> names = SplitFields(lines[component_row - 1], ',');
  const std::vector<std::string_view> comps = SplitFields(lines[component_row], ',');
  const size_t units_row = component_row + 1;
  const std::vector<std::string_view> units = units_row < lines.size()
                                                  ? SplitFields(lines[units_row], ',')
                                                  : std::vector<std::string_view>{};
  struct Segment {
    std::string label;
    size_t column;
    double angle_scale, length_scale;
  };
  std::vector<Segment> segments;
  for (size_t c = 2; c < names.size(); ++c) {
    const std::string_view label = Trim(names[c]);
    if (label.empty()) continue;
    for (size_t i = 0; i < 6; ++i) {
      if (c + i >= comps.size() || Trim(comps[c + i]) != kComponents[i]) {
        throw InputError(
            name,
            FilePosition::Line(component_row + 1, ColumnOfField(lines[component_row], ',',
                                                                std::min(c + i, comps.size()))),
            "RX,RY,RZ,TX,TY,TZ under segment " + Quote(label) +
                " (the Vicon Segments layout: helical rotation and origin)",
            c + i < comps.size() ? Quote(comps[c + i]) : "the end of the row");
      }
    }
    // §12.1 names exactly six components; a seventh (RW) before the next segment is an error.
    for (size_t i = c + 6; i < comps.size() && (i >= names.size() || Trim(names[i]).empty()); ++i) {
      if (Trim(comps[i]).empty()) continue;
      throw InputError(
          name, FilePosition::Line(component_row + 1, ColumnOfField(lines[component_row], ',', i)),
          "exactly RX,RY,RZ,TX,TY,TZ under segment " + Quote(label) +
              " (the Vicon Segments layout: helical rotation and origin)",
          "a further component " + Quote(comps[i]) + " (field " + std::to_string(i + 1) + ")");
    }
    const double a = GroupScale(name, lines, units_row, units, c, label, true);
    const double l = GroupScale(name, lines, units_row, units, c + 3, label, false);
    const size_t colon = label.rfind(':');
    segments.push_back(
        {std::string(colon == std::string_view::npos ? label : label.substr(colon + 1)), c, a, l});
  }
  if (segments.empty()) {
    throw InputError(name, FilePosition::Line(component_row), "segment names (Subject:Segment)",
                     "none");
  }
  std::vector<PoseTrack> poses(segments.size());
  for (size_t s = 0; s < segments.size(); ++s) poses[s].name = segments[s].label;
  std::optional<int64_t> first, previous;
  size_t row = units_row + 1;
  for (; row < lines.size() && !IsBlank(lines[row], ','); ++row) {
    const std::string_view line = lines[row];
    const auto fields = SplitFields(line, ',');
    if (fields.size() != comps.size()) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(comps.size()) + " comma-separated fields",
                       std::to_string(fields.size()));
    }
    const auto frame = ParseNumber(fields[0]);
    if (!frame || *frame != std::floor(*frame) || (previous && *frame != double(*previous + 1))) {
      throw InputError(
          name, FilePosition::Line(row + 1, 1),
          previous ? "frame number " + std::to_string(*previous + 1) : "a frame number",
          Quote(fields[0]));
    }
    previous = int64_t(*frame);
    if (!first) first = previous;
    if (poses[0].rotation.size() >= options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " frames", "more");
    }
    for (size_t s = 0; s < segments.size(); ++s) {
      std::array<double, 6> v{};
      for (size_t i = 0; i < 6; ++i) {
        const auto cell = Cell(name, line, ',', fields, segments[s].column + i, row + 1);
        v[i] = cell ? *cell : std::nan("");
      }
      CheckWholePose(name, line, row + 1, segments[s].label, segments[s].column, v);
      const double a = segments[s].angle_scale, l = segments[s].length_scale;
      poses[s].rotation.push_back(RotationFromVector(a * v[0], a * v[1], a * v[2]));
      poses[s].origin_mm.push_back({l * v[3], l * v[4], l * v[5]});
    }
  }
  const size_t frames = poses[0].rotation.size();
  if (frames == 0)
    throw InputError(name, FilePosition::Line(row + 1), "Segments data rows", "none");
  if (rec.frames == 0 && rec.markers.empty()) {
    rec.frames = frames;
    rec.rate_hz = options.rate_hz.value_or(*rate);
    CheckRate(name, rec.rate_hz, FilePosition::Line(component_row - 1, 1));
    rec.first_frame_number = uint64_t(std::max<int64_t>(*first, 0));
  } else if (frames != rec.frames ||
             uint64_t(std::max<int64_t>(*first, 0)) != rec.first_frame_number) {
    throw InputError(name, FilePosition::Line(component_row + 1),
                     "Segments rows for the Trajectories' frames " +
                         std::to_string(rec.first_frame_number) + " to " +
                         std::to_string(rec.first_frame_number + rec.frames - 1),
                     std::to_string(frames) + " rows from frame " + std::to_string(*first));
  }
  AddPoseChannels(rec, poses);
}

}  // namespace mocapnoise::io_internal
