// Plain CSV 6DOF columns (docs/c3d-format.md §12.3): NAME.tx|ty|tz with one rotation group,
// NAME.qw|qx|qy|qz, NAME.R11..R33 (R_ij, row i, column j) or NAME.euler_SEQ_1|2|3.

#include "io/pose_columns.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <string_view>

#include "io/column_units.h"
#include "io/text_util.h"
#include "mocapnoise/error.h"
#include "mocapnoise/pose.h"
#include "util/format.h"

namespace mocapnoise::io_internal {
namespace {

// The columns of one 6DOF body, by role: index into rec.columns, or -1.
struct PoseGroup {
  std::map<std::string, size_t> parts;  // "tx", "qw", "R23", "euler_1", ...
  std::string euler;                    // the sequence as written, when euler columns exist
  size_t first_header = 0;              // 0-based header field, for positions
};

bool IsPart(const std::string& s) {
  static const char* kParts[] = {"tx",  "ty",  "tz",  "qw",  "qx",  "qy",  "qz",  "R11",
                                 "R12", "R13", "R21", "R22", "R23", "R31", "R32", "R33"};
  return std::any_of(std::begin(kParts), std::end(kParts), [&](const char* p) { return s == p; });
}

double UnitScale(const std::string& unit, bool angle, bool* ok) {
  *ok = true;
  if (angle) {
    if (unit == "rad") return 1;
    if (unit == "deg" || unit == "°") return std::numbers::pi / 180;
  } else {
    if (unit.empty() || unit == "mm") return 1;
    if (unit == "cm") return 10;
    if (unit == "m") return 1000;
  }
  *ok = false;
  return 0;
}

// The context of one file's pose columns, for the helpers below and their errors.
struct PoseColumns {
  const std::vector<std::string>& headers;
  size_t header_line;
  const std::vector<size_t>& frame_line;
  const std::string& name;
  Recording& rec;

  FilePosition At() const { return FilePosition::Line(header_line); }
  double Value(const PoseGroup& g, const std::string& role, size_t k) const {
    return rec.columns[g.parts.at(role)].values[k];
  }
  // Frame k's data row; the header's line for a frame no single row gives (resampled).
  FilePosition Row(size_t k) const {
    const size_t line = k < frame_line.size() ? frame_line[k] : 0;
    return FilePosition::Line(line > 0 ? line : header_line);
  }
  std::string RowWords(size_t k) const {
    const size_t line = k < frame_line.size() ? frame_line[k] : 0;
    return line > 0 ? "" : " (frame " + std::to_string(k + 1) + ", resampled from several rows)";
  }
  // "columns B.qw, B.qx, B.qy, B.qz (fields 2-5)": the named roles' headers and field numbers.
  std::string Columns(const PoseGroup& g, const std::vector<std::string>& roles) const {
    std::string names;
    size_t lo = SIZE_MAX, hi = 0;
    for (const std::string& r : roles) {
      const std::string& column = rec.columns[g.parts.at(r)].name;
      names += (names.empty() ? "" : ", ") + column;
      const size_t f = size_t(std::find(headers.begin(), headers.end(), column) - headers.begin());
      lo = std::min(lo, f + 1);
      hi = std::max(hi, f + 1);
    }
    const std::string fields = lo == hi ? "field " + std::to_string(lo)
                                        : "fields " + std::to_string(lo) + "-" + std::to_string(hi);
    return "columns " + names + " (" + fields + ")";
  }
};

// Frame k's values of `roles`: true when all are numbers, false when all are empty or NaN (no
// pose); throws naming the row and columns when only some are, or one is infinite.
bool AllOrNone(const PoseColumns& pc, const std::string& body, const PoseGroup& g,
               const std::vector<std::string>& roles, const std::string& what, size_t k) {
  size_t numbers = 0;
  std::string odd;
  for (const std::string& r : roles) {
    const double v = pc.Value(g, r, k);
    if (std::isfinite(v)) ++numbers;
    if (std::isinf(v) && odd.empty()) odd = pc.rec.columns[g.parts.at(r)].name + " is infinite";
  }
  if (numbers == 0 && odd.empty()) return false;
  if (numbers == roles.size()) return true;
  if (odd.empty()) {
    for (const std::string& r : roles) {
      if (!std::isfinite(pc.Value(g, r, k)) && odd.empty()) {
        odd = pc.rec.columns[g.parts.at(r)].name + " is empty or NaN while the others are numbers";
      }
    }
  }
  throw InputError(pc.name, pc.Row(k),
                   what + " of body '" + body + "' in " + pc.Columns(g, roles) +
                       ": all numbers, or all empty for a frame without a pose",
                   odd + pc.RowWords(k));
}

const std::vector<std::string> kTranslation = {"tx", "ty", "tz"};
const std::vector<std::string> kQuaternion = {"qw", "qx", "qy", "qz"};
const std::vector<std::string> kMatrix = {"R11", "R12", "R13", "R21", "R22",
                                          "R23", "R31", "R32", "R33"};
const std::vector<std::string> kEuler = {"euler_1", "euler_2", "euler_3"};

// "euler_SEQ_i": "euler_" (6), three axis letters, '_', the angle's index 1, 2 or 3.
bool IsEulerPart(const std::string& part) {
  return part.starts_with("euler_") && part.size() == 11 && part[9] == '_' && part[10] >= '1' &&
         part[10] <= '3';
}

// A part as §12.3 spells it, whatever its case (B.TX, B.QW, B.r11, B.EULER_XYZ_1, as marker
// axes B.X are read): tx .. qz lower case, R11 .. R33 with an upper R; an Euler sequence keeps
// its letters, whose case is its meaning (rotated or fixed axes).
std::string CanonicalPart(const std::string& part) {
  std::string lower = Lower(part);
  if (IsPart(lower)) return lower;
  if (lower.size() == 3 && lower[0] == 'r' && IsPart("R" + lower.substr(1))) {
    return "R" + lower.substr(1);
  }
  if (IsEulerPart(lower)) return "euler_" + part.substr(6, 3) + lower.substr(9);
  return part;
}

// Columns NAME.PART of the pose parts, grouped by NAME.
std::map<std::string, PoseGroup> FindGroups(const PoseColumns& pc) {
  std::map<std::string, PoseGroup> groups;
  for (size_t c = 0; c < pc.rec.columns.size(); ++c) {
    const std::string& column = pc.rec.columns[c].name;
    const std::string base = UnitFromHeader(column).base;
    const size_t dot = base.rfind('.');
    if (dot == std::string::npos || dot == 0) continue;
    const std::string body = base.substr(0, dot), part = CanonicalPart(base.substr(dot + 1));
    std::string role = part;
    std::string euler;
    if (IsEulerPart(part)) {
      euler = part.substr(6, 3);
      role = std::string("euler_") + part[10];
    } else if (!IsPart(part)) {
      continue;
    }
    PoseGroup& g = groups[body];
    if (g.parts.empty()) {
      g.first_header =
          size_t(std::find(pc.headers.begin(), pc.headers.end(), column) - pc.headers.begin());
    }
    if (!euler.empty()) {
      if (!g.euler.empty() && g.euler != euler) {
        throw InputError(pc.name, pc.At(), "one Euler sequence for body '" + body + "'",
                         "euler_" + g.euler + " and euler_" + euler);
      }
      g.euler = euler;
    }
    if (!g.parts.emplace(role, c).second) {
      throw InputError(pc.name, pc.At(), "one column " + body + "." + part, "two");
    }
  }
  // §12.3: a group with an extra column (B.qq, B.q5, a lone B.x, B.euler_XYZ_4) is an error,
  // not a channel.
  for (const SignalColumn& col : pc.rec.columns) {
    const std::string base = UnitFromHeader(col.name).base;
    const size_t dot = base.rfind('.');
    if (dot == std::string::npos || dot == 0) continue;
    const std::string body = base.substr(0, dot), part = CanonicalPart(base.substr(dot + 1));
    if (groups.count(body) == 0 || IsPart(part) || IsEulerPart(part)) continue;
    const size_t field =
        size_t(std::find(pc.headers.begin(), pc.headers.end(), col.name) - pc.headers.begin());
    throw InputError(pc.name, pc.At(),
                     "a 6DOF layout for body '" + body + "' with only its pose columns (" + body +
                         ".tx, .ty, .tz with " + body +
                         ".qw .. .qz, .R11 .. .R33 or .euler_SEQ_1 .. _3)",
                     "column " + col.name + " (header field " + std::to_string(field + 1) +
                         "), which is no pose part");
  }
  return groups;
}

enum class Representation { kQuaternion, kMatrix, kEuler };

bool Has(const PoseGroup& g, std::initializer_list<const char*> roles) {
  return std::all_of(roles.begin(), roles.end(), [&](const char* r) { return g.parts.count(r); });
}

// Which rotation group body's columns form; throws when they form none, or more.
Representation CheckGroup(const PoseColumns& pc, const std::string& body, const PoseGroup& g) {
  const bool quaternion = Has(g, {"qw", "qx", "qy", "qz"});
  const bool matrix = Has(g, {"R11", "R12", "R13", "R21", "R22", "R23", "R31", "R32", "R33"});
  const bool euler = Has(g, {"euler_1", "euler_2", "euler_3"});
  const size_t rotation_parts =
      g.parts.size() - (g.parts.count("tx") + g.parts.count("ty") + g.parts.count("tz"));
  const size_t expected_parts = quaternion ? 4 : matrix ? 9 : euler ? 3 : 0;
  if (!Has(g, {"tx", "ty", "tz"}) || expected_parts == 0 || rotation_parts != expected_parts) {
    std::string found;
    for (const auto& part : g.parts) {
      found += (found.empty() ? "" : ", ") + pc.rec.columns[part.second].name;
    }
    // What the layout the columns started is missing (the translation, and the rotation form
    // of which some part is there).
    std::vector<std::string> wanted = {"tx", "ty", "tz"};
    auto started = [&](std::initializer_list<const char*> parts) {
      for (const char* p : parts) {
        if (g.parts.count(p)) return true;
      }
      return false;
    };
    if (started({"qw", "qx", "qy", "qz"})) {
      wanted.insert(wanted.end(), {"qw", "qx", "qy", "qz"});
    } else if (started({"R11", "R12", "R13", "R21", "R22", "R23", "R31", "R32", "R33"})) {
      wanted.insert(wanted.end(), {"R11", "R12", "R13", "R21", "R22", "R23", "R31", "R32", "R33"});
    } else if (started({"euler_1", "euler_2", "euler_3"})) {
      wanted.insert(wanted.end(), {"euler_1", "euler_2", "euler_3"});
    }
    std::string missing;
    for (const std::string& w : wanted) {
      if (!g.parts.count(w)) missing += (missing.empty() ? "" : ", ") + body + "." + w;
    }
    throw InputError(pc.name, pc.At(),
                     "a 6DOF layout for body '" + body + "': " + body +
                         ".tx, .ty, .tz with one of " + body + ".qw, .qx, .qy, .qz; " + body +
                         ".R11 ... .R33; or " + body + ".euler_SEQ_1, _2, _3 (header field " +
                         std::to_string(g.first_header + 1) + ")",
                     "columns " + found + (missing.empty() ? "" : "; missing " + missing));
  }
  return quaternion ? Representation::kQuaternion
         : matrix   ? Representation::kMatrix
                    : Representation::kEuler;
}

// The scale of a column's unit to mm or rad; throws for another unit.
double ScaleOf(const PoseColumns& pc, const PoseGroup& g, const char* role, bool angle) {
  const SignalColumn& col = pc.rec.columns[g.parts.at(role)];
  bool ok = false;
  const std::string unit = UnitFromHeader(col.name).unit;
  const double s = UnitScale(unit, angle, &ok);
  if (!ok) {
    throw InputError(
        pc.name, pc.At(),
        std::string(angle ? "an angle unit, [deg] or [rad]," : "a length unit, mm, cm or m,") +
            " for column " + col.name,
        "'" + unit + "'");
  }
  return s;
}

// How far from 1 a quaternion's norm may be (it is normalised): rounding in an export, not a
// wrong column or unit.
constexpr double kQuaternionNormTolerance = 0.01;

// The rotation of frame k written as a matrix: projected onto SO(3), NaN when blank.
RotationMatrix MatrixRotation(const PoseColumns& pc, const std::string& body, const PoseGroup& g,
                              size_t k) {
  if (!AllOrNone(pc, body, g, kMatrix, "a rotation matrix", k)) {
    return RotationFromQuaternion(0, 0, 0, 0);  // no pose
  }
  RotationMatrix m{};
  for (size_t i = 0; i < 9; ++i) {
    m[i] = pc.Value(g, "R" + std::to_string(i / 3 + 1) + std::to_string(i % 3 + 1), k);
  }
  const std::optional<RotationMatrix> r = NearestRotation(m);
  if (!r) {
    throw InputError(pc.name, pc.Row(k),
                     "a rotation matrix of body '" + body + "' in " + pc.Columns(g, kMatrix) +
                         " (R_ij row i, column j; orthonormal within 0.01, determinant +1)",
                     WhyNoRotation(m) + pc.RowWords(k));
  }
  return *r;
}

RotationMatrix QuaternionRotation(const PoseColumns& pc, const std::string& body,
                                  const PoseGroup& g, size_t k) {
  if (!AllOrNone(pc, body, g, kQuaternion, "a quaternion", k)) {
    return RotationFromQuaternion(0, 0, 0, 0);  // no pose
  }
  const double w = pc.Value(g, "qw", k), x = pc.Value(g, "qx", k), y = pc.Value(g, "qy", k),
               z = pc.Value(g, "qz", k);
  const RotationMatrix r = RotationFromQuaternion(w, x, y, z);
  const double norm = std::sqrt(w * w + x * x + y * y + z * z);
  // Exports round a unit quaternion (norm 1 within ~1e-4); a norm further off is a wrong column
  // or unit, as a matrix that is not orthonormal within 0.01 is (MatrixRotation).
  if (std::isnan(r[0]) || !(std::abs(norm - 1) <= kQuaternionNormTolerance)) {
    const double largest = std::max({std::abs(w), std::abs(x), std::abs(y), std::abs(z)});
    const std::string got =
        !std::isfinite(norm) ? "a norm too large to compute (a component of " +
                                   util::FormatNumber("%.3g", largest) + ")"
        : std::isnan(r[0]) ? "zero norm (" + util::FormatNumber("%.3g", norm) + "): no rotation"
                           : "norm " + util::FormatNumber("%.6g", norm) + ", not a unit quaternion";
    throw InputError(pc.name, pc.Row(k),
                     "a unit quaternion of body '" + body + "' in " + pc.Columns(g, kQuaternion) +
                         " (w, x, y, z; norm within 0.01 of 1, then normalised)",
                     got + pc.RowWords(k));
  }
  return r;
}

PoseTrack GroupPoses(const PoseColumns& pc, const std::string& body, const PoseGroup& g) {
  const Representation rep = CheckGroup(pc, body, g);
  std::optional<EulerSequence> sequence;
  double e_scale = 1;
  if (rep == Representation::kEuler) {
    sequence = ParseEulerSequence(g.euler);
    if (!sequence) {
      throw InputError(pc.name, pc.At(),
                       "an Euler sequence of three axes, no two in a row the same, upper case "
                       "for rotated axes (XYZ, ZYX, ZXZ...) or lower case for fixed ones (xyz), "
                       "in " +
                           pc.Columns(g, kEuler),
                       "euler_" + g.euler + " (body '" + body + "')");
    }
    e_scale = ScaleOf(pc, g, "euler_1", true);
    if (ScaleOf(pc, g, "euler_2", true) != e_scale || ScaleOf(pc, g, "euler_3", true) != e_scale) {
      throw InputError(pc.name, pc.At(),
                       "one angle unit for " + body + ".euler_" + g.euler + "_1..3",
                       "different ones");
    }
  }
  const double t_scale = ScaleOf(pc, g, "tx", false);
  PoseTrack p;
  p.name = body;
  p.rotation.resize(pc.rec.frames);
  p.origin_mm.resize(pc.rec.frames);
  for (size_t k = 0; k < pc.rec.frames; ++k) {
    const bool translation = AllOrNone(pc, body, g, kTranslation, "a translation", k);
    p.origin_mm[k] = {t_scale * pc.Value(g, "tx", k), t_scale * pc.Value(g, "ty", k),
                      t_scale * pc.Value(g, "tz", k)};
    switch (rep) {
      case Representation::kQuaternion:
        p.rotation[k] = QuaternionRotation(pc, body, g, k);
        break;
      case Representation::kEuler:
        p.rotation[k] = AllOrNone(pc, body, g, kEuler, "Euler angles " + g.euler, k)
                            ? RotationFromEuler(*sequence, e_scale * pc.Value(g, "euler_1", k),
                                                e_scale * pc.Value(g, "euler_2", k),
                                                e_scale * pc.Value(g, "euler_3", k))
                            : RotationFromQuaternion(0, 0, 0, 0);  // no pose
        break;
      case Representation::kMatrix:
        p.rotation[k] = MatrixRotation(pc, body, g, k);
        break;
    }
    // An empty translation beside a rotation is a broken row, not a gap (issue 15, outside
    // tester); an empty rotation is a frame without a pose whatever the translation (as QTM
    // writes a lost body's last origin beside an empty matrix).
    if (!translation && !std::isnan(p.rotation[k][0])) {
      std::vector<std::string> roles = kTranslation;
      const std::vector<std::string>& rotation = rep == Representation::kQuaternion ? kQuaternion
                                                 : rep == Representation::kMatrix   ? kMatrix
                                                                                    : kEuler;
      roles.insert(roles.end(), rotation.begin(), rotation.end());
      throw InputError(pc.name, pc.Row(k),
                       "a pose of body '" + body + "' in " + pc.Columns(g, roles) +
                           ": all numbers, or all empty for a frame without a pose",
                       "the translation " + pc.Columns(g, kTranslation) +
                           " is empty or NaN beside a rotation" + pc.RowWords(k));
    }
  }
  return p;
}

// Before resampling, each complete Euler group (B.euler_SEQ_1..3 in one known angle unit, no
// other rotation columns) becomes quaternion columns: B.qx, B.qy, B.qz in place of the angles
// and B.qw appended, so that cell means are taken of rotations (issue 15: near gimbal lock the
// mean of the angles is far from the mean rotation). A row with only some angles is an error.
void EulerToQuaternionColumns(std::vector<std::string>& headers,
                              std::vector<std::vector<double>>& values, const std::string& name,
                              const std::vector<size_t>& frame_line) {
  struct Euler {
    std::string sequence, unit;
    std::array<size_t, 3> column{SIZE_MAX, SIZE_MAX, SIZE_MAX};
    bool other_rotation = false, mixed = false;
  };
  std::map<std::string, Euler> groups;
  for (size_t c = 0; c < headers.size() && c < values.size(); ++c) {
    const HeaderUnit h = UnitFromHeader(headers[c]);
    const size_t dot = h.base.rfind('.');
    if (dot == std::string::npos || dot == 0) continue;
    const std::string part = CanonicalPart(h.base.substr(dot + 1)), body = h.base.substr(0, dot);
    if (IsEulerPart(part)) {
      Euler& e = groups[body];
      const std::string sequence = part.substr(6, 3);
      if ((!e.sequence.empty() && (e.sequence != sequence || e.unit != h.unit)) ||
          e.column[size_t(part[10] - '1')] != SIZE_MAX) {
        e.mixed = true;  // ExtractPoseColumns names what is wrong
      }
      e.sequence = sequence;
      e.unit = h.unit;
      e.column[size_t(part[10] - '1')] = c;
    } else if (IsPart(part) && part[0] != 't') {
      groups[body].other_rotation = true;
    }
  }
  for (const auto& [body, e] : groups) {
    bool ok = false;
    const double scale = UnitScale(e.unit, true, &ok);
    const std::optional<EulerSequence> sequence = ParseEulerSequence(e.sequence);
    if (e.other_rotation || e.mixed || !ok || !sequence ||
        std::count(e.column.begin(), e.column.end(), SIZE_MAX) > 0) {
      continue;  // not one Euler group: ExtractPoseColumns refuses it
    }
    const size_t rows = values[e.column[0]].size();
    std::vector<double> qw(rows);
    for (size_t k = 0; k < rows; ++k) {
      double angle[3];
      size_t numbers = 0;
      for (size_t i = 0; i < 3; ++i) {
        angle[i] = scale * values[e.column[i]][k];
        numbers += std::isfinite(angle[i]) ? 1 : 0;
      }
      if (numbers != 0 && numbers != 3) {
        const size_t line = k < frame_line.size() ? frame_line[k] : 0;
        throw InputError(name, FilePosition::Line(line),
                         "Euler angles " + e.sequence + " of body '" + body + "' in " +
                             headers[e.column[0]] + ", " + headers[e.column[1]] + ", " +
                             headers[e.column[2]] +
                             ": all numbers, or all empty for a frame without a pose",
                         std::to_string(numbers) + " of 3 numbers");
      }
      std::array<double, 4> q;  // w, x, y, z
      q.fill(std::numeric_limits<double>::quiet_NaN());
      if (numbers == 3) {
        const RotationMatrix r = RotationFromEuler(*sequence, angle[0], angle[1], angle[2]);
        const Eigen::Quaterniond e_q(
            Eigen::Matrix3d(Eigen::Matrix<double, 3, 3, Eigen::RowMajor>(r.data())));
        q = {e_q.w(), e_q.x(), e_q.y(), e_q.z()};
      }
      qw[k] = q[0];
      for (size_t i = 0; i < 3; ++i) values[e.column[i]][k] = q[i + 1];
    }
    headers[e.column[0]] = body + ".qx";
    headers[e.column[1]] = body + ".qy";
    headers[e.column[2]] = body + ".qz";
    headers.push_back(body + ".qw");
    values.push_back(std::move(qw));
  }
}

}  // namespace

void ContinuePoseColumns(std::vector<std::string>& headers,
                         std::vector<std::vector<double>>& values, const std::string& name,
                         const std::vector<size_t>& frame_line) {
  EulerToQuaternionColumns(headers, values, name, frame_line);
  std::map<std::string, std::array<size_t, 4>> quaternions;  // body -> qw, qx, qy, qz columns
  std::map<std::string, int> quaternion_parts;
  for (size_t c = 0; c < headers.size() && c < values.size(); ++c) {
    const HeaderUnit h = UnitFromHeader(headers[c]);
    const size_t dot = h.base.rfind('.');
    if (dot == std::string::npos || dot == 0) continue;
    const std::string part = CanonicalPart(h.base.substr(dot + 1)), body = h.base.substr(0, dot);
    if (part.size() == 2 && part[0] == 'q' && std::string_view("wxyz").find(part[1]) <= 3) {
      quaternions[body][std::string_view("wxyz").find(part[1])] = c;
      ++quaternion_parts[body];
    }
  }
  for (const auto& [body, q] : quaternions) {
    if (quaternion_parts[body] != 4) continue;
    std::array<double, 4> previous{};
    bool have = false;
    for (size_t k = 0; k < values[q[0]].size(); ++k) {
      std::array<double, 4> v{};
      double dot = 0;
      for (size_t i = 0; i < 4; ++i) {
        v[i] = values[q[i]][k];
        dot += v[i] * previous[i];
      }
      if (!std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) continue;
      if (have && dot < 0) {
        for (size_t i = 0; i < 4; ++i) values[q[i]][k] = v[i] = -v[i];
      }
      previous = v;
      have = true;
    }
  }
}

void ExtractPoseColumns(const std::vector<std::string>& headers, size_t header_line,
                        const std::vector<size_t>& frame_line, const std::string& name,
                        Recording& rec) {
  const PoseColumns pc{headers, header_line, frame_line, name, rec};
  const std::map<std::string, PoseGroup> groups = FindGroups(pc);
  if (groups.empty()) return;
  std::vector<PoseTrack> poses;
  std::vector<bool> consumed(rec.columns.size(), false);
  for (const auto& group : groups) {
    poses.push_back(GroupPoses(pc, group.first, group.second));
    for (const auto& part : group.second.parts) consumed[part.second] = true;
  }
  std::vector<SignalColumn> kept;
  for (size_t c = 0; c < rec.columns.size(); ++c) {
    if (!consumed[c]) kept.push_back(std::move(rec.columns[c]));
  }
  rec.columns = std::move(kept);
  AddPoseChannels(rec, poses);
}

}  // namespace mocapnoise::io_internal
