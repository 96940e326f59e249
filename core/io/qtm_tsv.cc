// Qualisys QTM 6DOF TSV export (docs/c3d-format.md §12.2): tab-separated KEY value lines
// (NO_OF_FRAMES, FREQUENCY, DATA_INCLUDED 6D, BODY_NAMES...), a header row "Frame, Time" then
// per body "NAME X, Y, Z, Roll, Pitch, Yaw, Residual, Rot[0] ... Rot[8]", then one row per
// frame. Rot[0..8] is the rotation matrix in column-major order (Rot[3 j + i] = R_ij, lab from
// body); the pose is read from it, not from Roll/Pitch/Yaw, whose convention is a QTM setting
// the file does not state.

#include <algorithm>
#include <cmath>

#include "io/pose_columns.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/pose.h"

namespace mocapnoise::io_internal {
namespace {

constexpr size_t kBodyColumns = 16;  // X Y Z Roll Pitch Yaw Residual Rot[0..8]

std::string Expected(size_t i, const std::string& body) {
  static const char* kNames[] = {"X", "Y", "Z", "Roll", "Pitch", "Yaw", "Residual"};
  if (i == 0) return body + " X";
  if (i < 7) return kNames[i];
  return "Rot[" + std::to_string(i - 7) + "]";
}

// Fields of a TSV line without the trailing empty field QTM writes after its last tab.
std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> f = SplitFields(line, '\t');
  if (f.size() > 1 && Trim(f.back()).empty()) f.pop_back();
  return f;
}

// Frame `line_no`'s pose of the body whose 16 fields start at field c, appended to `pose`: a
// body QTM did not find (§12.2) is a gap (NaN or empty cells in X, Y, Z or in all of
// Rot[0..8], or an all-zero matrix); a matrix or origin only partly numbers is an error.
void AppendPose(const std::string& name, std::string_view line,
                const std::vector<std::string_view>& fields, size_t c, size_t line_no,
                PoseTrack& pose) {
  double v[kBodyColumns];
  for (size_t i = 0; i < kBodyColumns; ++i) {
    const auto cell = Cell(name, line, '\t', fields, c + i, line_no);
    v[i] = cell ? *cell : std::nan("");
  }
  RotationMatrix m{};
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) m[3 * i + j] = v[7 + 3 * j + i];  // column-major
  }
  const auto numbers = [](const double* x, size_t n) {
    return size_t(std::count_if(x, x + n, [](double y) { return std::isfinite(y); }));
  };
  const size_t rot_numbers = numbers(v + 7, 9), origin_numbers = numbers(v, 3);
  const bool zero = std::all_of(m.begin(), m.end(), [](double x) { return x == 0; });
  if ((rot_numbers != 0 && rot_numbers != 9) || (origin_numbers != 0 && origin_numbers != 3)) {
    const bool rot = rot_numbers != 0 && rot_numbers != 9;
    throw InputError(name,
                     FilePosition::Line(line_no, ColumnOfField(line, '\t', c + (rot ? 7 : 0))),
                     std::string(rot ? "Rot[0..8]" : "X, Y, Z") + " of body '" + pose.name +
                         "' all numbers, or all empty or NaN for a frame without the body",
                     std::to_string(rot ? rot_numbers : origin_numbers) + " of " +
                         (rot ? "9" : "3") + " cells numbers");
  }
  const bool lost = rot_numbers == 0 || zero || origin_numbers == 0;
  const std::optional<RotationMatrix> r = lost ? std::nullopt : NearestRotation(m);
  if (!lost && !r) {
    throw InputError(name, FilePosition::Line(line_no, ColumnOfField(line, '\t', c + 7)),
                     "a rotation matrix in Rot[0..8] of body '" + pose.name +
                         "' (orthonormal within 0.01, determinant +1)",
                     WhyNoRotation(m));
  }
  pose.rotation.push_back(r ? *r : RotationFromQuaternion(0, 0, 0, 0));
  if (lost) {
    pose.origin_mm.push_back({std::nan(""), std::nan(""), std::nan("")});
  } else {
    pose.origin_mm.push_back({v[0], v[1], v[2]});  // QTM writes mm
  }
}

}  // namespace

bool LooksLikeQtmTsv(std::string_view text) {
  return StartsWithNoCase(DropByteOrderMark(text), "NO_OF_FRAMES\t");
}

Recording ReadQtm6d(const std::vector<std::string_view>& lines, const std::string& name,
                    const ReadOptions& options) {
  Recording rec;
  rec.path = name;
  rec.format = RecordingFormat::kCsv;
  std::optional<double> rate;
  std::vector<std::string> bodies;
  std::string data_included;
  size_t data_included_line = 1, frequency_line = 1;  // 1-based, for the errors' positions
  size_t row = 0;
  for (; row < lines.size() && !StartsWithNoCase(lines[row], "Frame\t"); ++row) {
    const auto f = Fields(lines[row]);
    const std::string key(Trim(f[0]));
    if (key == "FREQUENCY" && f.size() > 1) {
      rate = ParseNumber(Trim(f[1]));
      frequency_line = row + 1;
    }
    if (key == "DATA_INCLUDED" && f.size() > 1) {
      data_included = std::string(Trim(f[1]));
      data_included_line = row + 1;
    }
    if (key == "BODY_NAMES") {
      for (size_t i = 1; i < f.size(); ++i) bodies.emplace_back(Trim(f[i]));
    }
  }
  if (data_included != "6D") {
    throw InputError(name, FilePosition::Line(data_included_line),
                     "a QTM 6DOF export (DATA_INCLUDED 6D; QTM's 3D marker TSV is not read)",
                     data_included.empty() ? "no DATA_INCLUDED line" : Quote(data_included));
  }
  if (row == lines.size()) {
    throw InputError(name, FilePosition::Line(row), "a header row 'Frame<TAB>Time<TAB>...'",
                     "the end of the file");
  }
  if (!rate) {
    throw InputError(name, FilePosition::Line(1), "a FREQUENCY line with the rate in Hz", "none");
  }
  rec.rate_hz = options.rate_hz.value_or(*rate);
  CheckRate(name, rec.rate_hz, FilePosition::Line(options.rate_hz ? 1 : frequency_line));
  const std::vector<std::string_view> header = Fields(lines[row]);
  const size_t header_line = row + 1;
  auto header_error = [&](size_t field, const std::string& expected) {
    throw InputError(name, FilePosition::Line(header_line, ColumnOfField(lines[row], '\t', field)),
                     expected +
                         " (the QTM 6DOF layout: Frame, Time, then per body NAME X, Y, Z, "
                         "Roll, Pitch, Yaw, Residual, Rot[0] ... Rot[8])",
                     field < header.size() ? Quote(header[field]) : "the end of the row");
  };
  if (header.size() < 2 || Trim(header[1]) != "Time") header_error(1, "Time");
  if (bodies.empty()) throw InputError(name, FilePosition::Line(1), "a BODY_NAMES line", "none");
  if (header.size() != 2 + kBodyColumns * bodies.size()) {
    header_error(std::min(header.size(), 2 + kBodyColumns * bodies.size()),
                 std::to_string(2 + kBodyColumns * bodies.size()) + " columns for " +
                     std::to_string(bodies.size()) + " bodies");
  }
  for (size_t b = 0; b < bodies.size(); ++b) {
    for (size_t i = 0; i < kBodyColumns; ++i) {
      const size_t field = 2 + kBodyColumns * b + i;
      if (Trim(header[field]) != Expected(i, bodies[b]))
        header_error(field, Expected(i, bodies[b]));
    }
  }
  std::vector<PoseTrack> poses(bodies.size());
  for (size_t b = 0; b < bodies.size(); ++b) poses[b].name = bodies[b];
  std::optional<double> previous;
  for (++row; row < lines.size(); ++row) {
    const std::string_view line = lines[row];
    if (IsBlank(line, '\t')) continue;
    // QTM may end a row with a tab: one empty field more than the header is tolerated, but a
    // lost last body's empty cells are fields, not a trailing tab.
    std::vector<std::string_view> fields = SplitFields(line, '\t');
    if (fields.size() == header.size() + 1 && Trim(fields.back()).empty()) fields.pop_back();
    if (fields.size() != header.size()) {
      throw InputError(name, FilePosition::Line(row + 1),
                       std::to_string(header.size()) + " tab-separated fields",
                       std::to_string(fields.size()));
    }
    const auto frame = ParseNumber(Trim(fields[0]));
    if (!frame || *frame != std::floor(*frame) || (previous && *frame != *previous + 1)) {
      throw InputError(
          name, FilePosition::Line(row + 1, 1),
          previous ? "frame number " + std::to_string(int64_t(*previous) + 1) : "a frame number",
          Quote(fields[0]));
    }
    if (!previous) rec.first_frame_number = uint64_t(std::max(*frame, 0.0));
    previous = frame;
    if (++rec.frames > options.max_frames) {
      throw InputError(name, FilePosition::Line(row + 1),
                       "at most " + std::to_string(options.max_frames) + " frames", "more");
    }
    for (size_t b = 0; b < bodies.size(); ++b) {
      AppendPose(name, line, fields, 2 + kBodyColumns * b, row + 1, poses[b]);
    }
  }
  if (rec.frames == 0) throw InputError(name, FilePosition::Line(row + 1), "data rows", "none");
  AddPoseChannels(rec, poses);
  return rec;
}

}  // namespace mocapnoise::io_internal
