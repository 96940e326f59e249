// Text readers: Vicon Nexus CSV ("Trajectories" section), plain numeric CSV columns, TRC
// (OpenSim / Motion Analysis) and one-value-per-line series. Layouts: FORMAT.md §9-§10.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "util/large_buffer.h"

namespace mocapnoise {

std::string FilePosition::ToString() const {
  switch (kind) {
    case Kind::kByte:
      return "byte " + std::to_string(byte_offset);
    case Kind::kLine:
      return column ? "line " + std::to_string(line) + ", column " + std::to_string(column)
                    : "line " + std::to_string(line);
    default:
      return "";
  }
}

namespace {
std::string ErrorText(const std::string& file, const FilePosition& pos, const std::string& expected,
                      const std::string& found) {
  std::string where = pos.ToString();
  return file + ": " + (where.empty() ? "" : where + ": ") + "expected " + expected + ", found " +
         found;
}
}  // namespace

InputError::InputError(std::string file, FilePosition position, std::string expected,
                       std::string found)
    : std::runtime_error(ErrorText(file, position, expected, found)),
      file_(std::move(file)),
      position_(position),
      expected_(std::move(expected)),
      found_(std::move(found)) {}

namespace io_internal {

std::vector<std::string_view> SplitLines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<std::string_view> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    size_t end = line.find(delimiter, start);
    if (end == std::string_view::npos) {
      fields.push_back(line.substr(start));
      break;
    }
    fields.push_back(line.substr(start, end - start));
    start = end + 1;
  }
  return fields;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::optional<double> ParseNumber(std::string_view field) {
  field = Trim(field);
  if (field.empty()) return std::nullopt;
  if (field.front() == '+') field.remove_prefix(1);
  double v;
  auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
  if (ec == std::errc() && ptr == field.data() + field.size()) {
    if (std::isfinite(v)) return v;
    if (std::isnan(v)) return std::numeric_limits<double>::quiet_NaN();
    return std::nullopt;  // infinities are not data
  }
  if (field.size() <= 4) {
    std::string lower;
    for (char c : field) lower.push_back(char(std::tolower(static_cast<unsigned char>(c))));
    if (lower == "nan" || lower == "-nan") return std::numeric_limits<double>::quiet_NaN();
  }
  return std::nullopt;
}

uint64_t ColumnOfField(std::string_view line, char delimiter, size_t index) {
  uint64_t col = 1;
  for (size_t i = 0, f = 0; i < line.size() && f < index; ++i, ++col) {
    if (line[i] == delimiter) ++f;
  }
  return col;
}

std::string Quote(std::string_view s, size_t max_chars) {
  std::string out = "\"";
  for (char c : s.substr(0, max_chars)) {
    out += (std::isprint(static_cast<unsigned char>(c)) ? c : '?');
  }
  if (s.size() > max_chars) out += "...";
  return out + "\"";
}

}  // namespace io_internal

using namespace io_internal;

namespace {

bool StartsWithNoCase(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[i])) !=
        std::tolower(static_cast<unsigned char>(prefix[i]))) {
      return false;
    }
  }
  return true;
}

bool IsBlank(std::string_view line, char delimiter) {
  for (char c : line) {
    if (c != delimiter && !std::isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

MarkerTrack EmptyTrack(std::string label) {
  MarkerTrack m;
  m.label = std::move(label);
  return m;
}

void AppendSample(MarkerTrack& m, std::optional<double> x, std::optional<double> y,
                  std::optional<double> z) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool valid = x && y && z && std::isfinite(*x) && std::isfinite(*y) && std::isfinite(*z);
  m.x.push_back(valid ? *x : nan);
  m.y.push_back(valid ? *y : nan);
  m.z.push_back(valid ? *z : nan);
  m.flags.push_back(valid ? kSampleValid : 0);
}

void AppendGapFrames(std::vector<MarkerTrack>& markers, size_t count) {
  for (MarkerTrack& m : markers) {
    for (size_t i = 0; i < count; ++i) AppendSample(m, std::nullopt, std::nullopt, std::nullopt);
  }
}

void CheckRate(const std::string& name, double rate, FilePosition pos) {
  if (!std::isfinite(rate) || rate <= 0) {
    throw InputError(name, pos, "a positive sample rate in Hz", std::to_string(rate));
  }
}

// A cell that must be a number or empty (occlusion).
std::optional<double> Cell(const std::string& name, std::string_view line, char delim,
                           const std::vector<std::string_view>& fields, size_t i, size_t line_no) {
  if (i >= fields.size()) return std::nullopt;
  std::string_view f = Trim(fields[i]);
  if (f.empty()) return std::nullopt;
  auto v = ParseNumber(f);
  if (!v) {
    throw InputError(name, FilePosition::Line(line_no, ColumnOfField(line, delim, i)),
                     "a number or an empty cell", Quote(f));
  }
  return v;
}

std::string StripSubject(std::string_view label) {
  size_t colon = label.rfind(':');
  return std::string(colon == std::string_view::npos ? label : label.substr(colon + 1));
}

Recording ReadViconCsv(const std::vector<std::string_view>& lines, size_t component_row,
                       const std::string& name, const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = "csv";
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

  std::vector<std::string_view> names = SplitFields(lines[component_row - 1], ',');
  std::vector<std::string_view> comps = SplitFields(lines[component_row], ',');
  // Marker columns: a name at column c, with X,Y,Z at c, c+1, c+2 of the component row.
  std::vector<size_t> first_column;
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
    first_column.push_back(c);
  }
  if (rec.markers.empty()) {
    throw InputError(name, FilePosition::Line(component_row), "marker names (Subject:Marker)",
                     "none");
  }
  // Units row.
  size_t row = component_row + 1;
  if (row < lines.size()) {
    auto units = SplitFields(lines[row], ',');
    if (units.size() > 2 && !Trim(units[2]).empty() && !ParseNumber(units[2])) {
      rec.unit = std::string(Trim(units[2]));
      ++row;
    }
  }
  const size_t expected_fields = comps.size();
  std::optional<int64_t> previous_frame;
  for (; row < lines.size(); ++row) {
    std::string_view line = lines[row];
    if (IsBlank(line, ',')) break;  // end of the Trajectories section
    auto fields = SplitFields(line, ',');
    if (fields.size() != expected_fields) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(expected_fields) + " comma-separated fields",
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
      size_t c = first_column[k];
      AppendSample(rec.markers[k], Cell(name, line, ',', fields, c, row + 1),
                   Cell(name, line, ',', fields, c + 1, row + 1),
                   Cell(name, line, ',', fields, c + 2, row + 1));
    }
    if (++rec.frames > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " frames", "more");
    }
  }
  if (rec.frames == 0) {
    throw InputError(name, FilePosition::Line(row + 1), "at least one data row", "none");
  }
  return rec;
}

// Plain numeric columns with an optional header row. NAME.x/NAME.y/NAME.z (or _x, X...)
// triples become markers; a column named time/t (in s) gives the rate when --rate is absent.
Recording ReadPlainCsv(const std::vector<std::string_view>& lines, const std::string& name,
                       const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = "csv";
  size_t row = 0;
  while (row < lines.size() && (IsBlank(lines[row], ',') || Trim(lines[row]).starts_with("#")))
    ++row;
  if (row == lines.size())
    throw InputError(name, FilePosition::Line(1), "CSV data", "an empty file");
  auto first = SplitFields(lines[row], ',');
  std::vector<std::string> headers;
  bool has_header = false;
  for (auto f : first) {
    if (!Trim(f).empty() && !ParseNumber(f)) has_header = true;
  }
  for (size_t i = 0; i < first.size(); ++i) {
    headers.push_back(has_header ? std::string(Trim(first[i])) : "col" + std::to_string(i + 1));
  }
  if (has_header) ++row;
  const size_t ncols = headers.size();
  std::vector<std::vector<double>> cols(ncols);
  for (; row < lines.size(); ++row) {
    std::string_view line = lines[row];
    if (IsBlank(line, ',') || Trim(line).starts_with("#")) continue;
    auto fields = SplitFields(line, ',');
    if (fields.size() != ncols) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(ncols) + " comma-separated fields",
                       std::to_string(fields.size()));
    }
    for (size_t c = 0; c < ncols; ++c) {
      auto v = Cell(name, line, ',', fields, c, row + 1);
      cols[c].push_back(v ? *v : std::numeric_limits<double>::quiet_NaN());
    }
    if (cols[0].size() > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " rows", "more");
    }
  }
  rec.frames = cols.empty() ? 0 : cols[0].size();
  if (rec.frames == 0) throw InputError(name, FilePosition::Line(row + 1), "data rows", "none");

  auto lower = [](std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  std::optional<size_t> time_col;
  for (size_t c = 0; c < ncols; ++c) {
    std::string h = lower(headers[c]);
    if (h == "time" || h == "t" || h == "time_s" || h == "time (s)" || h == "timestamp")
      time_col = c;
  }
  std::optional<double> rate = options.rate_hz;
  if (!rate && time_col && rec.frames > 1) {
    const auto& t = cols[*time_col];
    double span = t.back() - t.front();
    if (std::isfinite(span) && span > 0) rate = double(rec.frames - 1) / span;
    rec.warnings.push_back("sample rate taken from column " + headers[*time_col]);
  }
  if (!rate) {
    throw InputError(name, FilePosition::Line(1),
                     "a sample rate: plain CSV columns carry none, pass --rate HZ or --tau0 S",
                     "no rate");
  }
  rec.rate_hz = *rate;
  CheckRate(name, rec.rate_hz, FilePosition::Line(1));

  // Group NAME.x, NAME.y, NAME.z into markers.
  auto split_axis = [&](const std::string& h) -> std::pair<std::string, int> {
    if (h.size() < 3) return {"", -1};
    char sep = h[h.size() - 2];
    char axis = char(std::tolower(static_cast<unsigned char>(h.back())));
    if ((sep == '.' || sep == '_') && axis >= 'x' && axis <= 'z') {
      return {h.substr(0, h.size() - 2), axis - 'x'};
    }
    return {"", -1};
  };
  std::vector<bool> used(ncols, false);
  for (size_t c = 0; c + 2 < ncols; ++c) {
    auto [base, axis] = split_axis(headers[c]);
    if (axis != 0) continue;
    auto [b1, a1] = split_axis(headers[c + 1]);
    auto [b2, a2] = split_axis(headers[c + 2]);
    if (b1 == base && b2 == base && a1 == 1 && a2 == 2) {
      MarkerTrack m = EmptyTrack(base);
      for (size_t f = 0; f < rec.frames; ++f) {
        AppendSample(m, cols[c][f], cols[c + 1][f], cols[c + 2][f]);
      }
      rec.markers.push_back(std::move(m));
      used[c] = used[c + 1] = used[c + 2] = true;
    }
  }
  for (size_t c = 0; c < ncols; ++c) {
    if (used[c] || (time_col && c == *time_col)) continue;
    std::string h = lower(headers[c]);
    if (h == "frame" || h == "frame#" || h == "index") continue;
    rec.columns.push_back({headers[c], std::move(cols[c])});
  }
  if (rec.markers.empty() && rec.columns.empty()) {
    throw InputError(name, FilePosition::Line(1), "at least one data column", "none");
  }
  return rec;
}

}  // namespace

Recording ReadCsv(std::string_view text, const std::string& name, const ReadOptions& options) {
  auto lines = SplitLines(text);
  // The Trajectories section of a Nexus export: the "Frame,Sub Frame" row after a line
  // that names the section.
  std::optional<size_t> component_row;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (StartsWithNoCase(Trim(lines[i]), "Trajectories")) {
      for (size_t j = i + 1; j < lines.size() && j < i + 6; ++j) {
        if (StartsWithNoCase(lines[j], "Frame,")) {
          component_row = j;
          break;
        }
      }
      if (component_row) break;
    }
  }
  if (!component_row) {
    for (size_t i = 0; i < lines.size(); ++i) {
      if (StartsWithNoCase(lines[i], "Frame,Sub Frame")) {
        component_row = i;
        break;
      }
    }
  }
  if (component_row) return ReadViconCsv(lines, *component_row, name, options);
  return ReadPlainCsv(lines, name, options);
}

Recording ReadTrc(std::string_view text, const std::string& name, const ReadOptions& options) {
  auto lines = SplitLines(text);
  Recording rec;
  rec.path = name;
  rec.format = "trc";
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

Recording ReadSeries(std::string_view text, const std::string& name, const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = "series";
  rec.unit = "";
  SignalColumn col{"series", {}};
  col.values.reserve(text.size() / 8 + 1);  // a guess; avoids most regrowth on long files
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  size_t line_no = 0;
  for (size_t pos = 0; pos < text.size();) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    std::string_view line = Trim(raw);
    if (line.empty() || line.front() == '#') continue;
    size_t sep = line.find_first_of(" \t,");
    std::string_view token = line.substr(0, sep);
    if (sep != std::string_view::npos && !Trim(line.substr(sep)).empty()) {
      throw InputError(name, FilePosition::Line(line_no, sep + 1), "one value per line",
                       Quote(line));
    }
    auto v = ParseNumber(token);
    if (!v)
      throw InputError(name, FilePosition::Line(line_no, 1), "a number (or nan)", Quote(token));
    col.values.push_back(*v);
    if (col.values.size() > options.max_frames) {
      throw InputError(name, FilePosition::Line(line_no),
                       "at most " + std::to_string(options.max_frames) + " values", "more");
    }
  }
  if (col.values.empty()) throw InputError(name, FilePosition::Line(1), "values", "none");
  col.values.shrink_to_fit();
  rec.frames = col.values.size();
  if (options.rate_hz) {
    rec.rate_hz = *options.rate_hz;
  } else {
    rec.rate_hz = 1.0;
    rec.warnings.push_back("no --rate/--tau0 given for a series; assuming tau0 = 1 s");
  }
  CheckRate(name, rec.rate_hz, FilePosition::None());
  rec.columns.push_back(std::move(col));
  return rec;
}

std::optional<Format> ParseFormat(std::string_view n) {
  if (n == "auto") return Format::kAuto;
  if (n == "c3d") return Format::kC3d;
  if (n == "csv") return Format::kCsv;
  if (n == "trc") return Format::kTrc;
  if (n == "series") return Format::kSeries;
  return std::nullopt;
}

std::string_view FormatName(Format f) {
  switch (f) {
    case Format::kC3d:
      return "c3d";
    case Format::kCsv:
      return "csv";
    case Format::kTrc:
      return "trc";
    case Format::kSeries:
      return "series";
    default:
      return "auto";
  }
}

namespace {
// The C3D signature: header byte 1 is 0x50 and byte 0 points at a parameter section inside
// the file whose fourth byte is a processor type (84 Intel, 85 DEC, 86 MIPS). A text file
// whose first word has 'P' second ("SPINE.x") fails the second test.
bool LooksLikeC3d(std::span<const uint8_t> bytes) {
  if (bytes.size() < 512 || bytes[1] != 0x50 || bytes[0] < 1) return false;
  const size_t parameters = (size_t(bytes[0]) - 1) * 512;
  return parameters + 4 <= bytes.size() && bytes[parameters + 3] >= 84 &&
         bytes[parameters + 3] <= 86;
}

// The whole file in an uninitialised, huge-page-backed buffer: ReadFileBytes' zero-filled
// vector costs a memset and a 4 KiB page fault per page before read() overwrites it all
// (measured: about a third of reading a 124 MB C3D).
util::LargeBuffer<uint8_t> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, FilePosition::None(), "a readable file", "cannot open it");
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, FilePosition::None(), "a regular file", "no size");
  in.seekg(0);
  util::LargeBuffer<uint8_t> bytes(static_cast<size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw InputError(path, FilePosition::None(), "a readable file", "a read error");
  }
  return bytes;
}
}  // namespace

Recording ReadRecording(const std::string& path, const ReadOptions& options) {
  const util::LargeBuffer<uint8_t> file = ReadWholeFile(path);
  const std::span<const uint8_t> bytes(file.data(), file.size());
  Format format = options.format;
  if (format == Format::kAuto) {
    std::string ext;
    if (size_t dot = path.rfind('.'); dot != std::string::npos) {
      for (char c : path.substr(dot + 1))
        ext.push_back(char(std::tolower(static_cast<unsigned char>(c))));
    }
    // The extension decides; the C3D signature (parameter block number, then 0x50) is only
    // consulted for names without a known one, so a CSV whose first column is "SPINE.x" stays
    // a CSV.
    if (ext == "c3d") {
      format = Format::kC3d;
    } else if (ext == "trc") {
      format = Format::kTrc;
    } else if (ext == "csv") {
      format = Format::kCsv;
    } else if (LooksLikeC3d(bytes)) {
      format = Format::kC3d;
    } else {
      format = Format::kSeries;
    }
  }
  if (format == Format::kC3d) return ReadC3d(bytes, path, options);
  std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (text.find('\0') != std::string_view::npos) {
    throw InputError(path, FilePosition::Byte(text.find('\0')),
                     "a text file for format " + std::string(FormatName(format)), "a NUL byte");
  }
  if (format == Format::kCsv) return ReadCsv(text, path, options);
  if (format == Format::kTrc) return ReadTrc(text, path, options);
  return ReadSeries(text, path, options);
}

void WriteC3d(const Recording& recording, const std::string& path, const C3dWriteOptions& options) {
  std::vector<uint8_t> bytes = EncodeC3d(recording, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out ||
      !out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()))) {
    throw std::runtime_error("cannot write " + path);
  }
}

}  // namespace mocapnoise
