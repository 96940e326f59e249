// 6DOF inputs, outside tester of issue 15: lost bodies in QTM 6DOF TSV are gaps (NaN, -nan or
// empty cells, also in the last body of a row), extra columns in an Euler group or a Vicon
// Segments subject and mixed units in a Segments units row are header errors, and an empty
// translation beside a rotation is an error, not a silent gap (docs/c3d-format.md §12).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "mocapnoise/error.h"
#include "mocapnoise/io.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 100;

std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

// A slowly turning body, frame k.
Eigen::Matrix3d Rotation(size_t k, uint32_t seed) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3 + 0.1 * seed, -0.5, 0.8).normalized();
  return Eigen::AngleAxisd(0.4 + 0.01 * double(k) + 0.05 * seed, axis).toRotationMatrix();
}
Eigen::Vector3d Origin(size_t k) { return {500 + 0.1 * double(k), 300, 1000 - 0.2 * double(k)}; }

// The 16 cells of one QTM body at frame k, or `lost` in every cell when k is in [lo, hi).
std::string QtmBody(size_t k, uint32_t seed, size_t lo, size_t hi, const std::string& lost,
                    bool lost_origin_too = true) {
  std::string s;
  const bool gone = k >= lo && k < hi;
  const Eigen::Vector3d t = Origin(k);
  for (int a = 0; a < 3; ++a) s += "\t" + (gone && lost_origin_too ? lost : G(t(a)));
  s += gone ? "\t" + lost + "\t" + lost + "\t" + lost + "\t" + lost : "\t0\t0\t0\t0.5";
  const Eigen::Matrix3d r = Rotation(k, seed);
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) s += "\t" + (gone ? lost : G(r(i, j)));  // column-major
  }
  return s;
}

// A QTM 6DOF export of `bodies` bodies (B0, B1...); the last one lost in frames [lo, hi).
std::string Qtm(size_t frames, size_t bodies, size_t lo, size_t hi, const std::string& lost,
                bool trailing_tab, uint32_t seed, bool lost_origin_too = true) {
  std::string s = "NO_OF_FRAMES\t" + std::to_string(frames) + "\nNO_OF_CAMERAS\t8\nNO_OF_BODIES\t" +
                  std::to_string(bodies) +
                  "\nFREQUENCY\t100\nNO_OF_ANALOG\t0\nDATA_INCLUDED\t6D\nBODY_NAMES";
  for (size_t b = 0; b < bodies; ++b) s += "\tB" + std::to_string(b);
  s += "\nFrame\tTime";
  for (size_t b = 0; b < bodies; ++b) {
    s += "\tB" + std::to_string(b) + " X\tY\tZ\tRoll\tPitch\tYaw\tResidual";
    for (int i = 0; i < 9; ++i) s += "\tRot[" + std::to_string(i) + "]";
  }
  s += "\n";
  for (size_t k = 0; k < frames; ++k) {
    s += std::to_string(k + 1) + "\t" + G(double(k) / kRateHz);
    for (size_t b = 0; b < bodies; ++b) {
      s += b + 1 == bodies ? QtmBody(k, seed, lo, hi, lost, lost_origin_too)
                           : QtmBody(k, seed + 1, 0, 0, lost);
    }
    s += trailing_tab ? "\t\n" : "\n";
  }
  return s;
}

Recording Read(const std::string& text, const std::string& name = "poses.csv") {
  ReadOptions o;
  o.rate_hz = kRateHz;
  return ReadCsv(text, name, o);
}

const std::vector<double>& Column(const Recording& rec, const std::string& name) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name) return c.values;
  }
  ADD_FAILURE() << "no column " << name;
  static const std::vector<double> none;
  return none;
}

void ExpectError(const std::string& text, const std::string& position,
                 const std::vector<std::string>& parts) {
  try {
    Read(text);
    ADD_FAILURE() << "no error for:\n" << text.substr(0, 400);
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(position), std::string::npos) << what;
    for (const std::string& p : parts) EXPECT_NE(what.find(p), std::string::npos) << what;
  }
}

TEST(PoseGaps, QtmLostBodyIsAGapWhateverItsCellsHold) {
  constexpr size_t kFrames = 300, kLo = 100, kHi = 160;
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    for (const char* lost : {"NaN", "nan", "-nan", "", " "}) {
      for (size_t bodies : {1, 2}) {
        for (bool trailing : {false, true}) {
          for (bool origin : {true, false}) {  // false: X, Y, Z kept, the matrix NaN
            const std::string what = std::string("'") + lost + "' bodies " +
                                     std::to_string(bodies) + " trailing " +
                                     std::to_string(trailing) + " origin " +
                                     std::to_string(origin) + " seed " + std::to_string(seed);
            Recording rec;
            try {
              rec = Read(Qtm(kFrames, bodies, kLo, kHi, lost, trailing, seed, origin), "p_6D.tsv");
            } catch (const InputError& e) {
              ADD_FAILURE() << what << ": " << e.what();
              continue;
            }
            const std::string body = "B" + std::to_string(bodies - 1);
            for (const char* ch : {".rx", ".ry", ".rz", ".tx", ".ty", ".tz"}) {
              const std::vector<double>& v = Column(rec, body + ch);
              ASSERT_EQ(v.size(), kFrames) << what;
              for (size_t k = 0; k < kFrames; ++k) {
                EXPECT_EQ(std::isnan(v[k]), k >= kLo && k < kHi) << what << " " << ch << " " << k;
              }
            }
            if (bodies == 2) {  // the other body stays whole
              for (double x : Column(rec, "B0.rx")) EXPECT_TRUE(std::isfinite(x)) << what;
            }
          }
        }
      }
    }
  }
}

TEST(PoseGaps, QtmPartlyNumericRotationOrOriginStaysAnError) {
  std::string text = Qtm(50, 1, 0, 0, "NaN", true, 1);
  // Line 20 (frame 12): Rot[4] NaN; field 2 + 7 + 4 = 13 (0-based).
  const size_t line_at = [&] {
    size_t at = 0;
    for (int l = 1; l < 20; ++l) at = text.find('\n', at) + 1;
    return at;
  }();
  auto with_cell = [&](size_t field, const std::string& cell) {
    std::string t = text;
    size_t a = line_at;
    for (size_t f = 0; f < field; ++f) a = t.find('\t', a) + 1;
    t.replace(a, t.find('\t', a) - a, cell);
    return t;
  };
  ExpectError(with_cell(13, "NaN"), "line 20, column", {"Rot[0..8]", "8 of 9 cells numbers"});
  ExpectError(with_cell(13, ""), "line 20, column", {"Rot[0..8]", "8 of 9 cells numbers"});
  ExpectError(with_cell(3, "nan"), "line 20, column", {"X, Y, Z", "2 of 3 cells numbers"});
  EXPECT_NO_THROW(Read(with_cell(8, "NaN")));  // the residual alone is not read
}

// Plain CSV Euler columns of body B, with one more header `extra` and its cells.
std::string EulerCsv(const std::string& extra, uint32_t seed) {
  std::string s = "t_s,B.tx,B.ty,B.tz,B.euler_XYZ_1 [deg],B.euler_XYZ_2 [deg],B.euler_XYZ_3 [deg]";
  s += extra.empty() ? "\n" : "," + extra + "\n";
  for (size_t k = 0; k < 40; ++k) {
    const Eigen::Vector3d e = Rotation(k, seed).eulerAngles(0, 1, 2) * 180 / M_PI;
    const Eigen::Vector3d t = Origin(k);
    s += G(double(k) / kRateHz) + "," + G(t(0)) + "," + G(t(1)) + "," + G(t(2)) + "," + G(e(0)) +
         "," + G(e(1)) + "," + G(e(2)) + (extra.empty() ? "\n" : ",1.5\n");
  }
  return s;
}

TEST(PoseGaps, AnExtraColumnInAnEulerGroupIsAnErrorNamingIt) {
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    EXPECT_NO_THROW(Read(EulerCsv("", seed)));
    for (const char* extra :
         {"B.euler_XYZ_4 [deg]", "B.euler_XYZ_0", "B.euler_XYZ_12", "B.euler_XYZ [deg]"}) {
      ExpectError(EulerCsv(extra, seed), "line 1",
                  {std::string("column ") + extra + " (header field 8)", "no pose part"});
    }
  }
}

// A Vicon Segments section of subject Subj:Plate; `components` and `units` after the two
// frame columns, each data row with `cells` values.
std::string Segments(const std::string& components, const std::string& units, size_t cells) {
  std::string s =
      "Segments\n100\n,,Subj:Plate,,,,,\nFrame,Sub Frame," + components + "\n,," + units + "\n";
  for (size_t k = 0; k < 30; ++k) {
    s += std::to_string(k + 1) + ",0";
    const double v[] = {5.7, 11.4, 17.1 + 0.01 * double(k), 500, 300, 1000, 0};
    for (size_t i = 0; i < cells; ++i) s += "," + G(v[i % 7]);
    s += "\n";
  }
  return s;
}

TEST(PoseGaps, ViconSegmentsSeventhComponentAndMixedUnitsAreErrors) {
  EXPECT_NO_THROW(Read(Segments("RX,RY,RZ,TX,TY,TZ", "deg,deg,deg,mm,mm,mm", 6)));
  EXPECT_NO_THROW(Read(Segments("RX,RY,RZ,TX,TY,TZ", "rad,rad,rad,m,m,m", 6)));
  ExpectError(Segments("RX,RY,RZ,TX,TY,TZ,RW", "deg,deg,deg,mm,mm,mm,deg", 7), "line 4, column 35",
              {"exactly RX,RY,RZ,TX,TY,TZ under segment \"Subj:Plate\"", "\"RW\" (field 9)"});
  ExpectError(Segments("RX,RY,RZ,TX,TY,TZ", "rad,deg,deg,mm,mm,mm", 6), "line 5, column 3",
              {"one angle unit", R"("rad", "deg", "deg" (fields 3-5))"});
  ExpectError(Segments("RX,RY,RZ,TX,TY,TZ", "deg,deg,rad,mm,mm,mm", 6), "line 5, column 3",
              {"one angle unit", R"("deg", "deg", "rad" (fields 3-5))"});
  ExpectError(Segments("RX,RY,RZ,TX,TY,TZ", "deg,deg,deg,m,mm,mm", 6), "line 5, column",
              {"one length unit", R"("m", "mm", "mm" (fields 6-8))"});
  ExpectError(Segments("RX,RY,RZ,TX,TY,TZ", "deg,deg,deg,mm,mm,", 6), "line 5, column",
              {"one length unit", R"("mm", "mm", "" (fields 6-8))"});
}

// A Segments row with some of a segment's six cells empty is damaged (an error naming the
// line, the segment and the empty components); all six empty is a frame without a pose.
TEST(PoseGaps, ViconSegmentsRowsAreAllOrNothing) {
  const std::string good = Segments("RX,RY,RZ,TX,TY,TZ", "deg,deg,deg,mm,mm,mm", 6);
  // Data row of frame 11 is line 16 of the file; its cells after "11,0,".
  const auto with_row = [&](const std::string& cells) {
    std::string s = good;
    const size_t at = s.find("\n11,0,") + 1;
    const size_t end = s.find('\n', at);
    return s.replace(at, end - at, "11,0," + cells);
  };
  const Recording gap = Read(with_row(",,,,,"));
  for (const char* ch : {"Plate.rx", "Plate.ry", "Plate.tz"}) {
    const std::vector<double>& v = Column(gap, ch);
    ASSERT_EQ(v.size(), 30U) << ch;
    for (size_t k = 0; k < v.size(); ++k) EXPECT_EQ(std::isnan(v[k]), k == 10) << ch << " " << k;
  }
  ExpectError(with_row("5.7,11.4,17.2,,300,1000"), "line 16, column 6",
              {"RX,RY,RZ,TX,TY,TZ of segment \"Plate\" all numbers, or all empty", "(fields 3-8)",
               "empty TX"});
  ExpectError(with_row(",,,500,300,1000"), "line 16", {"empty RX, RY, RZ"});
  ExpectError(with_row("5.7,NaN,17.2,500,300,1000"), "line 16", {"empty RY"});
}

// Quaternion CSV of body B; rows [lo, hi) with the cells `blank` (0-based fields) emptied.
std::string QuaternionCsv(size_t lo, size_t hi, const std::vector<size_t>& blank, uint32_t seed) {
  std::string s = "t_s,B.tx,B.ty,B.tz,B.qw,B.qx,B.qy,B.qz\n";
  for (size_t k = 0; k < 200; ++k) {
    const Eigen::Quaterniond q(Rotation(k, seed));
    const Eigen::Vector3d t = Origin(k);
    std::vector<std::string> f = {
        G(double(k) / kRateHz), G(t(0)), G(t(1)), G(t(2)), G(q.w()), G(q.x()), G(q.y()), G(q.z())};
    if (k >= lo && k < hi) {
      for (size_t b : blank) f[b] = (k % 2 ? "" : "NaN");
    }
    for (size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
    s += "\n";
  }
  return s;
}

TEST(PoseGaps, AnEmptyTranslationBesideARotationIsAnError) {
  for (uint32_t seed = 1; seed <= 3; ++seed) {
    // The tester's b13.csv: B.tx empty from row 786 on (one cell of the translation).
    ExpectError(QuaternionCsv(84, 150, {1}, seed), "line 86",
                {"a translation of body 'B'", "B.tx is empty or NaN"});
    // The whole translation empty beside a valid quaternion.
    ExpectError(QuaternionCsv(84, 150, {1, 2, 3}, seed), "line 86",
                {"a pose of body 'B'", "the translation columns B.tx, B.ty, B.tz (fields 2-4)",
                 "beside a rotation"});
    // A whole empty pose row stays a gap, and so does an empty quaternion beside a translation
    // (no rotation: no pose; rotation_motion_test's empty matrix).
    for (const std::vector<size_t>& blank :
         {std::vector<size_t>{1, 2, 3, 4, 5, 6, 7}, std::vector<size_t>{4, 5, 6, 7}}) {
      const Recording rec = Read(QuaternionCsv(84, 150, blank, seed));
      for (const char* ch : {"B.rx", "B.tz"}) {
        const std::vector<double>& v = Column(rec, ch);
        ASSERT_EQ(v.size(), 200U);
        for (size_t k = 0; k < v.size(); ++k) EXPECT_EQ(std::isnan(v[k]), k >= 84 && k < 150) << k;
      }
    }
  }
}

// A quaternion of 1e300 has no norm a double holds: said so, not "zero norm (inf)".
TEST(PoseGaps, AQuaternionTooLargeToNormaliseIsSaidSo) {
  std::string text = QuaternionCsv(0, 0, {}, 1);
  const size_t row = text.find("\n0.05,") + 1;  // frame 6, line 7
  size_t qw = row;
  for (int f = 0; f < 4; ++f) qw = text.find(',', qw) + 1;
  text.replace(qw, text.find(',', qw) - qw, "1e300");
  ExpectError(
      text, "line 7",
      {"a unit quaternion of body 'B'", "a norm too large to compute", "a component of 1e+300"});
  EXPECT_EQ(std::string::npos, [&] {
    try {
      Read(text);
    } catch (const InputError& e) {
      return std::string(e.what()).find("zero norm (");
    }
    return size_t{0};
  }());
}

// A quaternion whose norm is not 1 within 0.01 is a wrong column or unit, not rounding: refused
// at its line with its norm (normalising it would analyse whatever the columns hold).
TEST(PoseGaps, AQuaternionFarFromUnitNormIsRefusedAtItsLine) {
  for (const double factor : {2.0, 0.5, 1.02, 0.985}) {
    std::string text = QuaternionCsv(0, 0, {}, 3);
    const size_t row = text.find("\n0.05,") + 1;  // frame 6, line 7
    size_t at = row;
    for (int f = 0; f < 4; ++f) at = text.find(',', at) + 1;  // B.qw, the first quaternion column
    const size_t end = text.find('\n', at);                   // qw, qx, qy, qz end the row
    std::string scaled, cell;
    std::istringstream cells(text.substr(at, end - at));
    while (std::getline(cells, cell, ',')) {
      scaled += (scaled.empty() ? "" : ",") + std::to_string(std::stod(cell) * factor);
    }
    text.replace(at, end - at, scaled);
    ExpectError(
        text, "line 7",
        {"a unit quaternion of body 'B'", "norm within 0.01 of 1", "not a unit quaternion"});
  }
  // Rounding in an export passes (and is normalised).
  for (const double factor : {1.004, 0.996}) {
    std::string text = QuaternionCsv(0, 0, {}, 3);
    const size_t row = text.find("\n0.05,") + 1;
    size_t at = row;
    for (int f = 0; f < 4; ++f) at = text.find(',', at) + 1;
    const size_t next = text.find(',', at);
    text.replace(at, next - at, std::to_string(std::stod(text.substr(at, next - at)) * factor));
    EXPECT_NO_THROW(Read(text)) << factor;
  }
}

// --resample: Euler angles are averaged as rotations (quaternion cell means), so a row with
// only some of its angles is an error at its line, as without --resample.
TEST(PoseGaps, ResampledEulerRowWithSomeAnglesIsAnError) {
  std::string text = EulerCsv("", 2);
  const size_t row = text.find("\n0.1,") + 1;  // frame 11, line 12
  const size_t last = text.rfind(',', text.find('\n', row));
  text.replace(last + 1, text.find('\n', row) - last - 1, "");
  ReadOptions o;
  o.resample_hz = kRateHz;
  try {
    ReadCsv(text, "poses.csv", o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("line 12"), std::string::npos) << what;
    EXPECT_NE(what.find("Euler angles XYZ of body 'B'"), std::string::npos) << what;
    EXPECT_NE(what.find("2 of 3 numbers"), std::string::npos) << what;
  }
  // The whole file resampled: the same channels as read directly (rates equal, times on the
  // grid), within round-off of the quaternion round trip.
  const std::string clean = EulerCsv("", 2);
  const Recording direct = Read(clean), resampled = ReadCsv(clean, "poses.csv", o);
  for (const char* ch : {"B.rx", "B.ry", "B.rz", "B.tx"}) {
    const std::vector<double>& a = Column(direct, ch);
    const std::vector<double>& b = Column(resampled, ch);
    ASSERT_EQ(a.size(), b.size()) << ch;
    for (size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k], b[k], 1e-6) << ch << " " << k;
  }
}

}  // namespace
}  // namespace mocapnoise
