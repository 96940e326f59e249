// Plain numeric CSV columns with an optional header row. NAME.x/NAME.y/NAME.z (or _x, X...)
// triples become markers; a time column (time_column.h) gives the rate and the intervals
// when --rate is absent; the other columns (but frame/index) become SignalColumns with the
// unit their header names (column_units.h) or --unit.

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "io/column_units.h"
#include "io/csv_dialects.h"
#include "io/pose_columns.h"
#include "io/text_tracks.h"
#include "io/text_util.h"
#include "io/time_column.h"
#include "mocapnoise/error.h"
#include "mocapnoise/signal.h"
#include "util/format.h"

namespace mocapnoise::io_internal {
namespace {

struct PlainColumns {
  std::vector<std::string> headers;         // from the header row, else col1, col2...
  std::vector<std::vector<double>> values;  // per column; NaN for an empty cell
  size_t end_row = 0;                       // index one past the last line read
  std::vector<double> resolution;           // per column, when measured before resampling
  size_t header_line = 0;                   // 1-based line of the header row; 0 = none
  // Per frame, the 1-based line of its data row (0: a frame no single row gives, resampled
  // or a missing grid point), for the positions of errors found after the reading.
  std::vector<size_t> frame_line;
};

bool IsSkipped(std::string_view line) { return IsBlank(line, ',') || Trim(line).starts_with("#"); }

PlainColumns ReadColumns(const std::vector<std::string_view>& lines, const std::string& name,
                         const ReadOptions& options) {
  size_t row = 0;
  while (row < lines.size() && IsSkipped(lines[row])) ++row;
  if (row == lines.size())
    throw InputError(name, FilePosition::Line(1), "CSV data", "an empty file");
  auto first = SplitFields(lines[row], ',');
  PlainColumns out;
  bool has_header = false;
  for (auto f : first) {
    if (!Trim(f).empty() && !ParseNumber(f)) has_header = true;
  }
  if (has_header) {
    // Names may be quoted as our own CSV output quotes them (RFC 4180): "pos,a [mm]".
    uint64_t bad_column = 0;
    auto names = SplitQuotedFields(lines[row], ',', &bad_column);
    if (!names) {
      throw InputError(name, FilePosition::Line(row + 1, bad_column),
                       R"(a header field quoted as "name" ("" for a quote inside))",
                       "an unterminated quote or text after the closing quote");
    }
    for (const std::string& n : *names) out.headers.emplace_back(Trim(n));
    out.header_line = row + 1;
  } else {
    for (size_t i = 0; i < first.size(); ++i) out.headers.push_back("col" + std::to_string(i + 1));
  }
  if (has_header) ++row;
  const size_t ncols = out.headers.size();
  out.values.resize(ncols);
  for (; row < lines.size(); ++row) {
    std::string_view line = lines[row];
    if (IsSkipped(line)) continue;
    auto fields = SplitFields(line, ',');
    if (fields.size() != ncols) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(ncols) + " comma-separated fields",
                       std::to_string(fields.size()));
    }
    for (size_t c = 0; c < ncols; ++c) {
      auto v = Cell(name, line, ',', fields, c, row + 1);
      out.values[c].push_back(v ? *v : std::numeric_limits<double>::quiet_NaN());
    }
    out.frame_line.push_back(row + 1);
    if (out.values[0].size() > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " rows", "more");
    }
  }
  out.end_row = row;
  return out;
}

// "NAME.x" -> {"NAME", 0}; {"", -1} for a header that is no marker axis.
std::pair<std::string, int> SplitAxis(const std::string& h) {
  if (h.size() < 3) return {"", -1};
  char sep = h[h.size() - 2];
  char axis = char(std::tolower(static_cast<unsigned char>(h.back())));
  if ((sep == '.' || sep == '_') && axis >= 'x' && axis <= 'z') {
    return {h.substr(0, h.size() - 2), axis - 'x'};
  }
  return {"", -1};
}

// Millimetres per length unit; 0 for a unit that is no length.
double MmPerLength(const std::string& unit) {
  if (unit == "mm") return 1;
  if (unit == "cm") return 10;
  if (unit == "m") return 1000;
  return 0;
}

// A marker axis header, bare ("M1.x") or with a length unit ("M1.x [m]", "M1.x (m)",
// "M1.x_m"); `mm_per_unit` is 0 for a bare one (the recording's unit applies).
struct AxisHeader {
  std::string base;
  int axis = -1;
  double mm_per_unit = 0;
};

AxisHeader ParseAxisHeader(const std::string& h) {
  auto [base, axis] = SplitAxis(h);
  if (axis >= 0) return {base, axis, 0};
  const HeaderUnit hu = UnitFromHeader(h);
  const double mm = MmPerLength(hu.unit);
  if (mm == 0) return {};
  auto [b, a] = SplitAxis(hu.base);
  if (a < 0) return {};
  return {b, a, mm};
}

// The columns of each marker, in the order of their x columns: adjacent "M1.x", "M1.y", "M1.z"
// (with or without a unit), then among the other columns each name whose three axes appear
// once each, wherever they stand. A name with an axis missing or repeated stays loose columns
// and goes to *incomplete.
std::vector<std::array<size_t, 3>> MarkerTriples(const std::vector<std::string>& headers,
                                                 std::vector<std::string>* incomplete) {
  // Only the axis columns are kept (a file of 10^5 plain columns holds none of them).
  struct AxisColumn {
    size_t column;
    int axis;
    std::string base;
  };
  std::vector<AxisColumn> axes;
  for (size_t c = 0; c < headers.size(); ++c) {
    AxisHeader h = ParseAxisHeader(headers[c]);
    if (h.axis >= 0) axes.push_back({c, h.axis, std::move(h.base)});
  }
  std::vector<std::array<size_t, 3>> triples;
  std::vector<bool> taken(axes.size(), false);
  for (size_t i = 0; i + 2 < axes.size(); ++i) {
    const AxisColumn &a = axes[i], &b = axes[i + 1], &c = axes[i + 2];
    if (a.axis == 0 && b.axis == 1 && c.axis == 2 && b.column == a.column + 1 &&
        c.column == a.column + 2 && b.base == a.base && c.base == a.base) {
      triples.push_back({a.column, b.column, c.column});
      taken[i] = taken[i + 1] = taken[i + 2] = true;
    }
  }
  struct Axes {
    std::array<size_t, 3> column{};
    std::array<int, 3> seen{};
  };
  std::map<std::string, Axes> scattered;
  for (size_t i = 0; i < axes.size(); ++i) {
    if (taken[i]) continue;
    Axes& a = scattered[axes[i].base];
    a.column[size_t(axes[i].axis)] = axes[i].column;
    ++a.seen[size_t(axes[i].axis)];
  }
  for (const auto& [base, a] : scattered) {
    if (a.seen == std::array<int, 3>{1, 1, 1}) {
      triples.push_back(a.column);
    } else {
      incomplete->push_back(base);
    }
  }
  std::sort(triples.begin(), triples.end(),
            [](const auto& l, const auto& r) { return l[0] < r[0]; });
  return triples;
}

// Moves x, y, z triples into rec.markers and the other data columns into rec.columns.
// time_index: the time column's index, or SIZE_MAX for none.
// A triple whose headers name a length unit ("M1.x [m]") is converted to the recording's unit
// (rec.unit, which must then be a length).
void AssignColumns(PlainColumns& cols, size_t time_index, const std::string& unit,
                   const std::string& name, Recording& rec) {
  const size_t ncols = cols.headers.size();
  std::vector<bool> used(ncols, false);
  std::vector<std::string> bare;  // markers whose headers name no unit, with no --unit
  std::vector<std::string> incomplete;
  for (const std::array<size_t, 3>& xyz : MarkerTriples(cols.headers, &incomplete)) {
    const size_t c = xyz[0];
    const std::string base = ParseAxisHeader(cols.headers[c]).base;
    for (size_t k : xyz) {
      const double mm_per_unit = ParseAxisHeader(cols.headers[k]).mm_per_unit;
      double scale = 1;  // header unit -> rec.unit
      if (mm_per_unit > 0) {
        const double target = MmPerLength(rec.unit);
        if (target == 0) {
          throw InputError(name, FilePosition::Line(cols.header_line),
                           "--unit mm, cm or m beside marker column '" + cols.headers[k] +
                               "' (its header names a length)",
                           "--unit " + rec.unit);
        }
        scale = mm_per_unit / target;
        for (double& v : cols.values[k]) v *= scale;
      }
      const double q =
          k < cols.resolution.size() ? cols.resolution[k] * scale : SmallestStep(cols.values[k]);
      if (q > 0 && (rec.resolution == 0 || q < rec.resolution)) rec.resolution = q;
    }
    if (unit.empty() && ParseAxisHeader(cols.headers[c]).mm_per_unit == 0) bare.push_back(base);
    MarkerTrack m = EmptyTrack(base);
    for (size_t f = 0; f < rec.frames; ++f) {
      AppendSample(m, cols.values[xyz[0]][f], cols.values[xyz[1]][f], cols.values[xyz[2]][f]);
    }
    rec.markers.push_back(std::move(m));
    for (size_t k : xyz) used[k] = true;
  }
  if (!incomplete.empty()) {
    rec.warnings.push_back("columns " + incomplete[0] +
                           ".x/.y/.z do not name each axis once (one missing or repeated), so " +
                           incomplete[0] + " is no marker: its columns are analysed alone" +
                           (incomplete.size() > 1
                                ? " (also " + std::to_string(incomplete.size() - 1) + " more)"
                                : ""));
  }
  if (!bare.empty()) {  // as the C3D reader says for a missing POINT:UNITS
    rec.warnings.push_back(
        "marker columns " + bare[0] + ".x, .y, .z" +
        (bare.size() > 1 ? " and " + std::to_string(bare.size() - 1) + " more marker(s)" : "") +
        " name no unit, taken as mm (--unit names it, or a header unit: " + bare[0] + ".x [mm])");
  }
  for (size_t c = 0; c < ncols; ++c) {
    if (used[c] || c == time_index) continue;
    std::string h = Lower(cols.headers[c]);
    if (h == "frame" || h == "frame#" || h == "index") continue;
    std::string column_unit = UnitFromHeader(cols.headers[c]).unit;
    if (column_unit.empty()) column_unit = unit;
    const double q = c < cols.resolution.size() ? cols.resolution[c] : SmallestStep(cols.values[c]);
    rec.columns.push_back({cols.headers[c], std::move(cols.values[c]), column_unit, q});
  }
}

// Every column but the time column on the grid `g` (regular data: samples at their grid
// points, the rest gaps).
void SpreadOntoGrid(PlainColumns& cols, size_t time_index, const GridPlacement& g) {
  for (size_t c = 0; c < cols.values.size(); ++c) {
    if (c == time_index) continue;
    std::vector<double> out(size_t(g.grid_points), std::numeric_limits<double>::quiet_NaN());
    for (size_t i = 0; i < g.grid_index.size(); ++i)
      out[size_t(g.grid_index[i])] = cols.values[c][i];
    cols.values[c] = std::move(out);
  }
  std::vector<size_t> lines(size_t(g.grid_points), 0);
  for (size_t i = 0; i < g.grid_index.size(); ++i)
    lines[size_t(g.grid_index[i])] = cols.frame_line[i];
  cols.frame_line = std::move(lines);
}

// The rate from --rate or the time column, and the samples on a regular grid: regular times
// are used as they are (missing grid points are gaps), irregular ones are refused with their
// interval statistics unless --resample puts them on a grid.
void ApplyTimeColumn(PlainColumns& cols, const std::optional<TimeColumn>& time_col,
                     const std::string& name, const ReadOptions& options, Recording& rec) {
  if (!time_col || (options.rate_hz && time_col->unit != "frames" && !options.resample_hz)) {
    if (!options.rate_hz) {
      throw InputError(name, FilePosition::Line(1),
                       "a sample rate: plain CSV columns carry none, pass --rate HZ or --tau0 S "
                       "(or name a time column t_s, time_ms, Time (s), ...)",
                       "no rate");
    }
    if (time_col)
      rec.warnings.push_back("--rate given: column " + cols.headers[time_col->index] +
                             " is not used for the rate");
    rec.rate_hz = *options.rate_hz;
    return;
  }
  const std::string& header = cols.headers[time_col->index];
  if (time_col->unit == "frames" && !options.rate_hz) {
    throw InputError(name, FilePosition::Line(1),
                     "a rate for the frame numbers of column '" + header + "' (--rate HZ)",
                     "no rate");
  }
  // The resolution of the values as the file holds them, before any resampling.
  for (size_t c = 0; c < cols.values.size(); ++c)
    cols.resolution.push_back(SmallestStep(cols.values[c]));
  std::vector<double> t_s = cols.values[time_col->index];
  for (double& t : t_s) t = time_col->unit == "frames" ? t / *options.rate_hz : t * time_col->to_s;
  GridPlacement g = PlaceOnGrid(t_s, name, FilePosition::Line(cols.end_row), header);
  g.timing.unit = time_col->unit;
  if (options.resample_hz) {
    const int64_t points =
        CheckedResampledPoints(t_s, *options.resample_hz, options.max_frames, name);
    // Cell means of rotations, not of numbers (Euler groups become quaternion columns).
    ContinuePoseColumns(cols.headers, cols.values, name, cols.frame_line);
    for (size_t c = 0; c < cols.values.size(); ++c) {
      if (c == time_col->index) continue;
      cols.values[c] =
          ResampleOntoGrid(t_s, cols.values[c], *options.resample_hz, options.max_gap_s);
    }
    rec.frames = size_t(points);
    cols.frame_line.assign(rec.frames, 0);  // cell means: no one row per frame
    rec.rate_hz = *options.resample_hz;
    NoteResampling(g, header, *options.resample_hz, options.max_gap_s, rec.warnings);
  } else if (!g.regular) {
    RefuseIrregularTimes(g, header, name, FilePosition::Line(cols.end_row));
  } else {
    rec.rate_hz = time_col->unit == "frames" ? *options.rate_hz : g.rate_hz;
    if (g.timing.missing_samples > 0) {
      CheckGridPoints(g, options.max_frames, name, FilePosition::Line(cols.end_row));
      SpreadOntoGrid(cols, time_col->index, g);
      rec.frames = size_t(g.grid_points);
      rec.warnings.push_back(std::to_string(g.timing.missing_samples) +
                             " missing sample(s) in column " + header + " are gaps");
    }
    rec.warnings.push_back("sample rate taken from column " + header);
  }
  rec.timing = g.timing;
}

}  // namespace

Recording ReadPlainCsv(const std::vector<std::string_view>& lines, const std::string& name,
                       const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = RecordingFormat::kCsv;
  PlainColumns cols = ReadColumns(lines, name, options);
  rec.frames = cols.values.empty() ? 0 : cols.values[0].size();
  if (rec.frames == 0) {
    throw InputError(name, FilePosition::Line(cols.end_row + 1), "data rows", "none");
  }

  const std::optional<TimeColumn> time_col = FindTimeColumn(cols.headers);
  ApplyTimeColumn(cols, time_col, name, options, rec);
  CheckRate(name, rec.rate_hz, FilePosition::Line(1));
  rec.unit = options.unit.empty() ? "mm" : options.unit;
  const size_t time_index = time_col ? time_col->index : SIZE_MAX;
  AssignColumns(cols, time_index, options.unit, name, rec);
  if (cols.header_line > 0) {
    ExtractPoseColumns(cols.headers, cols.header_line, cols.frame_line, name, rec);
  }
  if (rec.markers.empty()) rec.unit = options.unit;  // columns carry their own units
  if (rec.markers.empty() && rec.columns.empty()) {
    throw InputError(name, FilePosition::Line(1), "at least one data column", "none");
  }
  return rec;
}

}  // namespace mocapnoise::io_internal
