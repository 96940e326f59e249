// TRC (OpenSim / Motion Analysis, docs/c3d-format.md §10): a PathFileType line, a row of header
// keys and one of their values, "Frame#<TAB>Time<TAB>marker...", the X1 Y1 Z1 row, then one
// tab-separated row per frame.

#include <algorithm>
#include <map>

#include "io/text_tracks.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {

using namespace io_internal;

namespace {

// Reads the rate and units of the header rows into `rec`.
void ReadTrcHeader(const std::vector<std::string_view>& lines, const std::string& name,
                   const ReadOptions& options, Recording& rec) {
  if (lines.size() < 5 || !StartsWithNoCase(lines[0], "PathFileType")) {
    throw InputError(name, FilePosition::Line(1), "a TRC header starting with PathFileType",
                     lines.empty() ? "an empty file" : Quote(lines[0]));
  }
  auto keys = SplitFields(lines[1], '\t');
  auto values = SplitFields(lines[2], '\t');
  std::map<std::string, std::string> header;
  for (size_t i = 0; i < keys.size() && i < values.size(); ++i) {
    header[std::string(Trim(keys[i]))] = std::string(Trim(values[i]));
  }
  double rate = 0;
  if (auto it = header.find("DataRate"); it != header.end()) {
    auto v = ParseNumber(it->second);
    if (!v) {
      throw InputError(name, FilePosition::Line(3), "DataRate as a number", Quote(it->second));
    }
    rate = *v;
  } else if (!options.rate_hz) {
    throw InputError(name, FilePosition::Line(2), "a DataRate key", Quote(lines[1]));
  }
  rec.rate_hz = options.rate_hz.value_or(rate);
  CheckRate(name, rec.rate_hz, FilePosition::Line(3));
  if (auto it = header.find("Units"); it != header.end() && !it->second.empty())
    rec.unit = it->second;
}

// Adds the markers of the name row to `rec`; returns the column of each marker's X.
std::vector<size_t> ReadTrcMarkers(const std::vector<std::string_view>& lines,
                                   const std::string& name, Recording& rec) {
  auto names = SplitFields(lines[3], '\t');
  if (names.size() < 3 || !StartsWithNoCase(Trim(names[0]), "Frame")) {
    throw InputError(name, FilePosition::Line(4), "a 'Frame#<TAB>Time<TAB>marker...' row",
                     Quote(lines[3]));
  }
  std::vector<size_t> first_column;
  for (size_t c = 2; c < names.size(); ++c) {
    std::string_view label = Trim(names[c]);
    if (label.empty()) continue;
    rec.markers.push_back(EmptyTrack(std::string(label)));
    first_column.push_back(c);
  }
  if (rec.markers.empty()) throw InputError(name, FilePosition::Line(4), "marker names", "none");
  return first_column;
}

}  // namespace

Recording ReadTrc(std::string_view text, const std::string& name, const ReadOptions& options) {
  auto lines = SplitLines(text);
  Recording rec;
  rec.path = name;
  rec.format = RecordingFormat::kTrc;
  ReadTrcHeader(lines, name, options, rec);
  const std::vector<size_t> first_column = ReadTrcMarkers(lines, name, rec);
  const size_t max_fields = first_column.back() + 3;
  for (size_t row = 5; row < lines.size(); ++row) {
    std::string_view line = lines[row];
    if (IsBlank(line, '\t')) continue;
    auto fields = SplitFields(line, '\t');
    for (size_t i = max_fields; i < fields.size(); ++i) {
      if (!Trim(fields[i]).empty()) {
        throw InputError(name, FilePosition::Line(row + 1, ColumnOfField(line, '\t', i)),
                         std::to_string(max_fields) + " tab-separated fields",
                         "more (" + Quote(fields[i]) + ")");
      }
    }
    auto frame = ParseNumber(fields[0]);
    if (!frame) {
      throw InputError(name, FilePosition::Line(row + 1, 1), "a frame number", Quote(fields[0]));
    }
    if (rec.frames == 0) rec.first_frame_number = uint64_t(std::max(0.0, *frame));
    for (size_t k = 0; k < rec.markers.size(); ++k) {
      size_t c = first_column[k];
      auto x = Cell(name, line, '\t', fields, c, row + 1);
      auto y = Cell(name, line, '\t', fields, c + 1, row + 1);
      auto z = Cell(name, line, '\t', fields, c + 2, row + 1);
      AppendSample(rec.markers[k], x, y, z);
    }
    if (++rec.frames > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " frames", "more");
    }
  }
  if (rec.frames == 0) throw InputError(name, FilePosition::Line(6), "data rows", "none");
  return rec;
}

}  // namespace mocapnoise
