// One value per line (the frequency-stability text layout); '#' starts a comment line.
// Scans the text in place rather than through SplitLines: series files can be long.

#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {

using namespace io_internal;

Recording ReadSeries(std::string_view text, const std::string& name, const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = RecordingFormat::kSeries;
  rec.unit = options.unit;
  SignalColumn col{"series", {}, options.unit};
  col.values.reserve(text.size() / 8 + 1);  // a guess; avoids most regrowth on long files
  text = DropByteOrderMark(text);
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

}  // namespace mocapnoise
