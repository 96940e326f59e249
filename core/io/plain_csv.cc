// Plain numeric CSV columns with an optional header row. NAME.x/NAME.y/NAME.z (or _x, X...)
// triples become markers; a column named time/t (in s) gives the rate when --rate is absent;
// the other columns (but frame/index) become SignalColumns.

#include <cctype>
#include <cmath>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>
#include <utility>

#include "io/csv_dialects.h"
#include "io/text_tracks.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"

namespace mocapnoise::io_internal {
namespace {

struct PlainColumns {
  std::vector<std::string> headers;         // from the header row, else col1, col2...
  std::vector<std::vector<double>> values;  // per column; NaN for an empty cell
  size_t end_row = 0;                       // index one past the last line read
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
  for (size_t i = 0; i < first.size(); ++i) {
    out.headers.push_back(has_header ? std::string(Trim(first[i])) : "col" + std::to_string(i + 1));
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
    if (out.values[0].size() > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " rows", "more");
    }
  }
  out.end_row = row;
  return out;
}

std::optional<size_t> FindTimeColumn(const std::vector<std::string>& headers) {
  std::optional<size_t> time_col;
  for (size_t c = 0; c < headers.size(); ++c) {
    std::string h = Lower(headers[c]);
    if (h == "time" || h == "t" || h == "time_s" || h == "time (s)" || h == "timestamp")
      time_col = c;  // the last one wins
  }
  return time_col;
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

// Moves x, y, z triples into rec.markers and the other data columns into rec.columns.
void AssignColumns(PlainColumns& cols, std::optional<size_t> time_col, Recording& rec) {
  const size_t ncols = cols.headers.size();
  std::vector<bool> used(ncols, false);
  for (size_t c = 0; c + 2 < ncols; ++c) {
    auto [base, axis] = SplitAxis(cols.headers[c]);
    if (axis != 0) continue;
    auto [b1, a1] = SplitAxis(cols.headers[c + 1]);
    auto [b2, a2] = SplitAxis(cols.headers[c + 2]);
    if (b1 == base && b2 == base && a1 == 1 && a2 == 2) {
      MarkerTrack m = EmptyTrack(base);
      for (size_t f = 0; f < rec.frames; ++f) {
        AppendSample(m, cols.values[c][f], cols.values[c + 1][f], cols.values[c + 2][f]);
      }
      rec.markers.push_back(std::move(m));
      used[c] = used[c + 1] = used[c + 2] = true;
    }
  }
  for (size_t c = 0; c < ncols; ++c) {
    if (used[c] || (time_col && c == *time_col)) continue;
    std::string h = Lower(cols.headers[c]);
    if (h == "frame" || h == "frame#" || h == "index") continue;
    rec.columns.push_back({cols.headers[c], std::move(cols.values[c])});
  }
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

  const std::optional<size_t> time_col = FindTimeColumn(cols.headers);
  std::optional<double> rate = options.rate_hz;
  if (!rate && time_col && rec.frames > 1) {
    const auto& t = cols.values[*time_col];
    double span = t.back() - t.front();
    if (!(std::isfinite(span) && span > 0)) {
      auto shown = [](double v) {
        std::ostringstream o;
        o << std::setprecision(9) << v;
        return o.str();
      };
      throw InputError(name, FilePosition::Line(cols.end_row),
                       "a time column '" + cols.headers[*time_col] + "'" +
                           " that increases from the first row to the last (or pass --rate HZ)",
                       "times from " + shown(t.front()) + " to " + shown(t.back()));
    }
    rate = double(rec.frames - 1) / span;
    rec.warnings.push_back("sample rate taken from column " + cols.headers[*time_col]);
  }
  if (!rate) {
    throw InputError(name, FilePosition::Line(1),
                     "a sample rate: plain CSV columns carry none, pass --rate HZ or --tau0 S",
                     "no rate");
  }
  rec.rate_hz = *rate;
  CheckRate(name, rec.rate_hz, FilePosition::Line(1));

  AssignColumns(cols, time_col, rec);
  if (rec.markers.empty() && rec.columns.empty()) {
    throw InputError(name, FilePosition::Line(1), "at least one data column", "none");
  }
  return rec;
}

}  // namespace mocapnoise::io_internal
