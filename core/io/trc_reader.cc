// TRC (OpenSim / Motion Analysis, docs/c3d-format.md §10): a PathFileType line, a row of header
// keys and one of their values, "Frame#<TAB>Time<TAB>marker...", the X1 Y1 Z1 row, then one
// tab-separated row per frame. The Time column is checked like a CSV time column
// (time_column.h): irregular intervals are refused with their statistics unless --resample.

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "io/text_tracks.h"
#include "io/text_util.h"
#include "io/time_column.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/signal.h"
#include "util/format.h"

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

std::string Number(double v) { return util::FormatNumber("%g", v); }

// The Time column (seconds) of every data row: regular times keep the file's rate and put
// missing frames in as gaps; irregular ones are refused with their interval statistics, or put
// on a grid of --resample HZ. Not checked when --rate overrides the file (as for CSV) or when
// the rows carry no times.
void ApplyTrcTimes(const std::vector<double>& t_s, size_t last_line, const std::string& name,
                   const ReadOptions& options, Recording& rec) {
  if (t_s.size() < 2) return;
  if (options.rate_hz && !options.resample_hz) {
    rec.warnings.push_back("--rate given: column Time is not used for the rate");
    return;
  }
  GridPlacement g = PlaceOnGrid(t_s, name, FilePosition::Line(last_line), "Time");
  g.timing.unit = "s";
  if (options.resample_hz) {
    const int64_t points =
        CheckedResampledPoints(t_s, *options.resample_hz, options.max_frames, name);
    rec.resolution = MarkersSmallestStep(rec.markers);
    rec.resolution_stated = false;
    ResampleTracks(rec.markers, t_s, *options.resample_hz, options.max_gap_s);
    rec.frames = size_t(points);
    rec.rate_hz = *options.resample_hz;
    NoteResampling(g, "Time", *options.resample_hz, options.max_gap_s, rec.warnings);
  } else if (!g.regular) {
    RefuseIrregularTimes(g, "Time", name, FilePosition::Line(last_line));
  } else {
    if (std::abs(g.rate_hz / rec.rate_hz - 1) > 0.01) {
      rec.warnings.push_back("DataRate " + Number(rec.rate_hz) +
                             " Hz, but column Time is spaced at " + Number(g.rate_hz) +
                             " Hz; the DataRate is used");
    }
    if (g.timing.missing_samples > 0) {
      CheckGridPoints(g, options.max_frames, name, FilePosition::Line(last_line));
      SpreadTracksOntoGrid(rec.markers, g.grid_index, g.grid_points);
      rec.frames = size_t(g.grid_points);
      rec.warnings.push_back(std::to_string(g.timing.missing_samples) +
                             " missing frame(s) in column Time are gaps");
    }
  }
  rec.timing = g.timing;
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
  std::vector<double> t_s;
  size_t last_line = 0;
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
    // The time of the row: every row has one, or none has (then nothing is checked).
    const std::string_view time = fields.size() > 1 ? Trim(fields[1]) : std::string_view();
    if (rec.frames > 0 && time.empty() != t_s.empty()) {
      throw InputError(name, FilePosition::Line(row + 1, ColumnOfField(line, '\t', 1)),
                       "a time on every row or on none", time.empty() ? "none" : Quote(time));
    }
    if (!time.empty()) {
      auto t = ParseNumber(time);
      if (!t || !std::isfinite(*t)) {
        throw InputError(name, FilePosition::Line(row + 1, ColumnOfField(line, '\t', 1)),
                         "a time in seconds", Quote(time));
      }
      t_s.push_back(*t);
    }
    last_line = row + 1;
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
  ApplyTrcTimes(t_s, last_line, name, options, rec);
  return rec;
}

}  // namespace mocapnoise
