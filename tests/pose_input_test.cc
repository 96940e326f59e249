// 6DOF inputs (issue 15, What to build 2; acceptance 2 and 5): poses written in the layouts
// the readers support (plain CSV quaternion, matrix and Euler columns; Vicon Nexus Segments;
// QTM 6DOF TSV) from synthetic rotations with known noise, read back into NAME.rx..tz. The
// truth is the simulated noise itself; the Euler angles are decomposed by the test's own
// closed forms, not by the code under test.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/model.h"
#include "mocapnoise/pose.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 100;

struct Poses {
  std::vector<Eigen::Matrix3d> r;
  std::vector<Eigen::Vector3d> t_mm;
  std::vector<Eigen::Vector3d> noise_rad;  // the rotation noise n_k: R_k = R0 Exp(n_k)
};

// R_k = R0 Exp(n_k) with n_k from `rotation` per axis (rad), t_k = t0 + d_k (mm).
Poses Simulate(const std::array<NoiseModel, 3>& rotation, const NoiseModel& translation,
               int64_t frames, uint64_t seed, const Eigen::Vector3d& pose0 = {0.9, -1.2, 2.1}) {
  std::vector<double> n[3], d[3];
  for (int a = 0; a < 3; ++a) {
    n[a] = SimulateSeries(rotation[a], frames, 1 / kRateHz, seed * 31 + a);
    d[a] = SimulateSeries(translation, frames, 1 / kRateHz, seed * 31 + 10 + a);
  }
  const Eigen::Matrix3d r0 = Eigen::AngleAxisd(pose0.norm(), pose0.normalized()).toRotationMatrix();
  Poses p;
  for (int64_t k = 0; k < frames; ++k) {
    const auto i = size_t(k);
    const Eigen::Vector3d phi(n[0][i], n[1][i], n[2][i]);
    const double angle = phi.norm();
    const Eigen::Matrix3d e = angle > 0 ? Eigen::AngleAxisd(angle, phi / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
    p.r.push_back(r0 * e);
    p.t_mm.push_back(Eigen::Vector3d(400, -250, 1100) + Eigen::Vector3d(d[0][i], d[1][i], d[2][i]));
    p.noise_rad.push_back(phi);
  }
  return p;
}

std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Plain CSV, quaternion columns; frames whose bit is set in `flip` are written as -q.
std::string QuaternionCsv(const Poses& p, const std::vector<bool>& flip = {}) {
  std::string s = "t_s,B.qw,B.qx,B.qy,B.qz,B.tx,B.ty,B.tz\n";
  for (size_t k = 0; k < p.r.size(); ++k) {
    Eigen::Quaterniond q(p.r[k]);
    if (!flip.empty() && flip[k]) q.coeffs() = -q.coeffs();
    s += G(double(k) / kRateHz) + "," + G(q.w()) + "," + G(q.x()) + "," + G(q.y()) + "," +
         G(q.z()) + "," + G(p.t_mm[k].x()) + "," + G(p.t_mm[k].y()) + "," + G(p.t_mm[k].z()) + "\n";
  }
  return s;
}

std::string MatrixCsv(const Poses& p) {
  std::string s = "t_s,B.tx [mm],B.ty [mm],B.tz [mm]";
  for (int i = 1; i <= 3; ++i) {
    for (int j = 1; j <= 3; ++j) s += ",B.R" + std::to_string(i) + std::to_string(j);
  }
  s += "\n";
  for (size_t k = 0; k < p.r.size(); ++k) {
    s += G(double(k) / kRateHz);
    for (int a = 0; a < 3; ++a) s += "," + G(p.t_mm[k](a));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) s += "," + G(p.r[k](i, j));
    }
    s += "\n";
  }
  return s;
}

// Intrinsic XYZ: R = Rx(a) Ry(b) Rz(c), so R02 = sin b, R12 = -sin a cos b, R22 = cos a cos b,
// R01 = -cos b sin c, R00 = cos b cos c (Diebel 2006 eq. 287 ff.). Extrinsic zyx is the same
// matrix product read the other way: R = Rx(c) Ry(b) Rz(a) for the fixed axes z, y, x.
Eigen::Vector3d EulerXyz(const Eigen::Matrix3d& r) {
  return {std::atan2(-r(1, 2), r(2, 2)), std::asin(r(0, 2)), std::atan2(-r(0, 1), r(0, 0))};
}

std::string EulerCsv(const Poses& p, bool extrinsic_zyx, bool degrees) {
  const std::string seq = extrinsic_zyx ? "zyx" : "XYZ";
  const std::string unit = degrees ? " [deg]" : " [rad]";
  std::string s = "t_s,B.tx,B.ty,B.tz";
  for (int i = 1; i <= 3; ++i) s += ",B.euler_" + seq + "_" + std::to_string(i) + unit;
  s += "\n";
  const double scale = degrees ? 180 / M_PI : 1;
  for (size_t k = 0; k < p.r.size(); ++k) {
    Eigen::Vector3d e = EulerXyz(p.r[k]);
    if (extrinsic_zyx) e = Eigen::Vector3d(e(2), e(1), e(0));
    s += G(double(k) / kRateHz);
    for (int a = 0; a < 3; ++a) s += "," + G(p.t_mm[k](a));
    for (int a = 0; a < 3; ++a) s += "," + G(scale * e(a));
    s += "\n";
  }
  return s;
}

std::string ViconSegments(const Poses& p) {
  std::string s = "Segments\n" + G(kRateHz) +
                  "\n,,Subj:B,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
                  ",,deg,deg,deg,mm,mm,mm\n";
  for (size_t k = 0; k < p.r.size(); ++k) {
    const Eigen::AngleAxisd aa(p.r[k]);
    const Eigen::Vector3d h = aa.angle() * 180 / M_PI * aa.axis();
    s += std::to_string(k + 1) + ",0," + G(h.x()) + "," + G(h.y()) + "," + G(h.z()) + "," +
         G(p.t_mm[k].x()) + "," + G(p.t_mm[k].y()) + "," + G(p.t_mm[k].z()) + "\n";
  }
  return s;
}

std::string QtmHeader(size_t frames, const std::string& rot8 = "Rot[8]") {
  return "NO_OF_FRAMES\t" + std::to_string(frames) +
         "\nNO_OF_CAMERAS\t4\nNO_OF_BODIES\t1\nFREQUENCY\t" + G(kRateHz) +
         "\nNO_OF_ANALOG\t0\nANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2020-01-22, "
         "17:47:17\t1.0\nDATA_INCLUDED\t6D\nBODY_NAMES\tB\nFrame\tTime\tB "
         "X\tY\tZ\tRoll\tPitch\tYaw\tResidual\tRot[0]\tRot[1]\tRot[2]\tRot[3]\tRot[4]\tRot[5]\tRot["
         "6]"
         "\tRot[7]\t" +
         rot8 + "\t\n";
}

std::string Qtm(const Poses& p) {
  std::string s = QtmHeader(p.r.size());
  for (size_t k = 0; k < p.r.size(); ++k) {
    s += std::to_string(k + 1) + "\t" + G(double(k) / kRateHz);
    for (int a = 0; a < 3; ++a) s += "\t" + G(p.t_mm[k](a));
    s += "\t0\t0\t0\t1.5";  // Roll, Pitch, Yaw (not read), Residual
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 3; ++i) s += "\t" + G(p.r[k](i, j));  // column-major
    }
    s += "\t\n";
  }
  return s;
}

Recording Read(const std::string& text) {
  ReadOptions o;
  o.rate_hz = kRateHz;
  return ReadCsv(text, "poses.csv", o);
}

const std::vector<double>& Column(const Recording& rec, const std::string& name) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name) return c.values;
  }
  ADD_FAILURE() << "no column " << name;
  static const std::vector<double> none;
  return none;
}

const char* const kChannels[] = {"B.rx", "B.ry", "B.rz", "B.tx", "B.ty", "B.tz"};

NoiseModel White(double sigma) {
  NoiseModel m;
  m.h_0 = 2 * sigma * sigma / kRateHz;
  return m;
}

double MaxDifference(const Recording& a, const Recording& b) {
  double worst = 0;
  for (const char* c : kChannels) {
    const std::vector<double>& x = Column(a, c);
    const std::vector<double>& y = Column(b, c);
    EXPECT_EQ(x.size(), y.size()) << c;
    for (size_t k = 0; k < std::min(x.size(), y.size()); ++k) {
      worst = std::max(worst, std::abs(x[k] - y[k]));
    }
  }
  return worst;
}

TEST(PoseInput, SignFlippedQuaternionsChangeNothingBitForBit) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 2000, seed);
    Rng rng(seed);
    std::vector<bool> flip(p.r.size());
    for (auto&& f : flip) f = rng.Uniform() < 0.5;
    const Recording a = Read(QuaternionCsv(p)), b = Read(QuaternionCsv(p, flip));
    EXPECT_EQ(MaxDifference(a, b), 0.0) << "seed " << seed;
    EXPECT_EQ(a.columns.size(), 6U);
    EXPECT_EQ(a.columns.at(0).unit, "mrad");
    EXPECT_EQ(a.columns.at(3).unit, "mm");
  }
}

// The header line of `text` with each `from` replaced by its `to`.
std::string Renamed(const std::string& text,
                    const std::vector<std::pair<std::string, std::string>>& names) {
  const size_t end = text.find('\n');
  std::string header = text.substr(0, end);
  for (const auto& [from, to] : names) {
    for (size_t at = 0; (at = header.find(from, at)) != std::string::npos; at += to.size()) {
      header.replace(at, from.size(), to);
    }
  }
  return header + text.substr(end);
}

// An outside tester's find (issue 15): B.TX, B.QW ... were read as seven unit-less plain
// columns. Pose parts are read whatever their case, as marker axes (B.X) are; an Euler
// sequence keeps its case (rotated or fixed axes), sign flips are continued as for lower case.
TEST(PoseInput, UpperCasePartsAreThePoseColumns) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 500, seed);
    Rng rng(seed);
    std::vector<bool> flip(p.r.size());
    for (auto&& f : flip) f = rng.Uniform() < 0.5;
    const Recording lower = Read(QuaternionCsv(p));
    const Recording upper = Read(Renamed(QuaternionCsv(p, flip), {{".qw", ".QW"},
                                                                  {".qx", ".QX"},
                                                                  {".qy", ".Qy"},
                                                                  {".qz", ".QZ"},
                                                                  {".tx", ".TX"},
                                                                  {".ty", ".TY"},
                                                                  {".tz", ".tZ"}}));
    ASSERT_EQ(upper.columns.size(), 6U) << "seed " << seed;
    EXPECT_EQ(MaxDifference(lower, upper), 0.0) << "seed " << seed;
    EXPECT_EQ(upper.columns.at(0).unit, "mrad");
    const Recording matrix = Read(MatrixCsv(p));
    EXPECT_EQ(MaxDifference(matrix, Read(Renamed(MatrixCsv(p), {{".R", ".r"}, {".t", ".T"}}))),
              0.0);
    for (const bool zyx : {false, true}) {
      const std::string euler = EulerCsv(p, zyx, true);
      const Recording e = Read(euler);
      EXPECT_EQ(MaxDifference(e, Read(Renamed(euler, {{".euler_", ".EULER_"}, {".t", ".T"}}))), 0.0)
          << "seed " << seed << (zyx ? " zyx" : " XYZ");
    }
  }
}

TEST(PoseInput, QuaternionMatrixEulerHelicalAndQtmGiveTheSameChannels) {
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 1500, seed,
                             Eigen::Vector3d(0.3 * double(seed), -0.7, 0.4 * double(seed) - 1));
    const Recording q = Read(QuaternionCsv(p));
    // Round-off of the representations and the decomposition: 1e-12 mrad is 1e-15 rad.
    const std::pair<const char*, std::string> others[] = {
        {"matrix", MatrixCsv(p)},
        {"euler XYZ rad", EulerCsv(p, false, false)},
        {"euler zyx deg", EulerCsv(p, true, true)},
        {"vicon helical", ViconSegments(p)},
        {"qtm", Qtm(p)}};
    for (const auto& [what, text] : others) {
      EXPECT_LE(MaxDifference(q, Read(text)), 1e-9) << what << ", seed " << seed;
    }
  }
}

TEST(PoseInput, MicroradianNoiseIsNotDrownedByRoundOff) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const double sigma_rad = 1e-6;
    const Poses p =
        Simulate({White(sigma_rad), White(sigma_rad), White(sigma_rad)}, White(0.01), 4000, seed);
    const Recording rec = Read(QuaternionCsv(p));
    // phi_k = Log(Rbar^T R0 Exp(n_k)) = n_k - nbar to first order: the recovered noise minus
    // the truth (both centred) must be far below the noise itself.
    for (int a = 0; a < 3; ++a) {
      const std::vector<double>& phi = Column(rec, kChannels[a]);
      double mean_phi = 0, mean_n = 0;
      for (size_t k = 0; k < phi.size(); ++k) {
        mean_phi += phi[k] / 1000 / double(phi.size());
        mean_n += p.noise_rad[k](a) / double(phi.size());
      }
      double err2 = 0, n2 = 0;
      for (size_t k = 0; k < phi.size(); ++k) {
        const double e = (phi[k] / 1000 - mean_phi) - (p.noise_rad[k](a) - mean_n);
        err2 += e * e;
        n2 += (p.noise_rad[k](a) - mean_n) * (p.noise_rad[k](a) - mean_n);
      }
      EXPECT_LT(std::sqrt(err2 / n2), 1e-6) << "axis " << a << ", seed " << seed;
    }
  }
}

TEST(PoseInput, GlobalRotationAndTranslationChangeNothing) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 1500, seed);
    const Recording a = Read(MatrixCsv(p));
    const Eigen::Matrix3d g =
        Eigen::AngleAxisd(0.4 * double(seed), Eigen::Vector3d(1, 2, -1).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d c(-3000, 1200, 50);
    for (size_t k = 0; k < p.r.size(); ++k) {
      p.r[k] = g * p.r[k];
      p.t_mm[k] = g * p.t_mm[k] + c;
    }
    // Relative to the channels' size (0.1-0.3 mrad, 0.05 mm): 1e-9.
    EXPECT_LE(MaxDifference(a, Read(MatrixCsv(p))), 1e-10) << "seed " << seed;
  }
}

struct Counts {
  int inside = 0, cases = 0;
  std::string misses;
  void Check(bool in, const std::string& what) {
    ++cases;
    inside += in;
    if (!in) misses += "\n  " + what;
  }
};

// As for marker bodies (body_recovery_test): white + random walk per axis; the ADEV at tau0
// and the fitted h_0 must hold the truth in their own 95 % intervals in >= 90 % of 20 seeds.
// The seeds cycle through the layouts.
TEST(PoseInput, KnownNoiseRecoveredWithinItsOwnIntervals) {
  Counts adev, h0;
  ModelGrid grid;
  grid.tau0_s = 1 / kRateHz;
  const double tau0[] = {grid.tau0_s};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    std::array<NoiseModel, 3> rot;
    for (int a = 0; a < 3; ++a) {
      rot[a] = White(1e-4 * (1 + 0.5 * a));
      rot[a].h_m2 = rot[a].h_0 / (2 * 100.0 * 2 * M_PI * M_PI / 3);  // crossover at 10 s
    }
    NoiseModel trans = White(0.03);
    trans.h_m2 = trans.h_0 / (2 * 100.0 * 2 * M_PI * M_PI / 3);
    const Poses p = Simulate(rot, trans, int64_t{1} << 14, 7919 * seed);
    const std::string text = seed % 4 == 0   ? QuaternionCsv(p)
                             : seed % 4 == 1 ? EulerCsv(p, false, true)
                             : seed % 4 == 2 ? ViconSegments(p)
                                             : Qtm(p);
    const Recording rec = Read(text);
    AnalysisSpec spec;
    spec.curve.confidence = 0.95;
    spec.fit = FitOptions{};
    spec.fit->seed = seed;
    spec.fit->gm = 0;
    spec.fit->sin = 0;
    ProgressSink sink;
    const AnalysisResult r = Analyze(rec, spec, sink);
    ASSERT_EQ(r.channels.size(), 6U);
    for (size_t c = 0; c < 6; ++c) {
      const ChannelResult& ch = r.channels[c];
      ASSERT_EQ(ch.name, kChannels[c]);
      const NoiseModel& model = c < 3 ? rot[c] : trans;
      const double scale = c < 3 ? 1e6 : 1;  // rad^2 -> mrad^2
      const double dev0 = std::sqrt(scale * TotalAvar(model, tau0, grid)[0]);
      const DeviationPoint& pt = ch.curves.at(0).second.at(0);
      const std::string tag = ch.name + " seed " + std::to_string(seed);
      adev.Check(dev0 >= pt.lo && dev0 <= pt.hi, tag + " ADEV(tau0) " + std::to_string(dev0));
      ASSERT_TRUE(ch.fit && ch.fit->has_ci) << tag;
      const double h = scale * model.h_0;
      h0.Check(h >= ch.fit->ci_h_0.lo && h <= ch.fit->ci_h_0.hi, tag + " h0 " + std::to_string(h));
    }
  }
  for (const auto& [what, c] : {std::pair{"ADEV(tau0)", &adev}, std::pair{"h0", &h0}}) {
    std::printf("%s: %d/%d inside%s\n", what, c->inside, c->cases, c->misses.c_str());
    EXPECT_GE(c->inside, int(0.9 * c->cases));
  }
}

// Bad layouts: each an InputError naming the file, the line (and column where there is one)
// and what was expected.
void ExpectInputError(const std::string& text, const std::string& position,
                      const std::string& expected_part) {
  try {
    Read(text);
    ADD_FAILURE() << "no error for:\n" << text.substr(0, 300);
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("poses.csv"), std::string::npos) << what;
    EXPECT_NE(what.find(position), std::string::npos) << what;
    EXPECT_NE(what.find(expected_part), std::string::npos) << what;
  }
}

// `text` without the CSV column whose header cell starts with `name`.
std::string DropColumn(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line, out;
  size_t drop = std::string::npos;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
    if (drop == std::string::npos) {
      for (size_t i = 0; i < cells.size(); ++i) {
        if (cells[i].rfind(name, 0) == 0) drop = i;
      }
    }
    std::string kept;
    for (size_t i = 0; i < cells.size(); ++i) {
      if (i != drop) kept += (kept.empty() ? "" : ",") + cells[i];
    }
    out += kept + "\n";
  }
  return out;
}

TEST(PoseInput, UnrecognisedLayoutsAreRejectedWithWhereAndWhat) {
  const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 50, 3);
  // QTM: a header column that is not the layout's.
  std::string qtm = Qtm(p);
  qtm.replace(qtm.find("Rot[8]"), 6, "Rot[9]");
  ExpectInputError(qtm, "line 11, column", "Rot[8]");
  std::string qtm3d = Qtm(p);
  qtm3d.replace(qtm3d.find("DATA_INCLUDED\t6D"), 16, "DATA_INCLUDED\t3D");
  ExpectInputError(qtm3d, "line 9:", "DATA_INCLUDED 6D");  // its own line (issue 15), not 1
  ExpectInputError(qtm3d.substr(0, qtm3d.find("DATA_INCLUDED")) +
                       qtm3d.substr(qtm3d.find('\n', qtm3d.find("DATA_INCLUDED")) + 1),
                   "line 1:", "no DATA_INCLUDED line");
  // QTM: a matrix that is no rotation.
  std::string bad_rot = QtmHeader(3);
  for (int k = 1; k <= 3; ++k) {
    bad_rot += std::to_string(k) + "\t0\t1\t2\t3\t0\t0\t0\t1\t1\t0\t0\t0\t2\t0\t0\t0\t1\t\n";
  }
  ExpectInputError(bad_rot, "line 12, column", "rotation matrix");
  // Vicon Segments with a quaternion-like component row.
  std::string vicon = ViconSegments(p);
  vicon.replace(vicon.find("RZ"), 2, "RW");
  ExpectInputError(vicon, "line 4, column", "RX,RY,RZ,TX,TY,TZ");
  std::string vicon_unit = ViconSegments(p);
  vicon_unit.replace(vicon_unit.find(",,deg"), 5, ",,grad");
  ExpectInputError(vicon_unit, "line 5", "deg or rad");
  // Plain CSV: a quaternion missing a component, an unknown Euler sequence, no angle unit.
  std::string partial = QuaternionCsv(p);
  partial.replace(partial.find("B.qz"), 4, "B.qq");
  ExpectInputError(partial, "line 1", "6DOF layout for body 'B'");
  // A layout with a part missing names what is missing.
  ExpectInputError(DropColumn(QuaternionCsv(p), "B.qz"), "line 1", "; missing B.qz");
  ExpectInputError(DropColumn(DropColumn(QuaternionCsv(p), "B.tx"), "B.tz"), "line 1",
                   "; missing B.tx, B.tz");
  std::string sequence = EulerCsv(p, false, true);
  for (size_t at; (at = sequence.find("euler_XYZ")) != std::string::npos;) {
    sequence.replace(at, 9, "euler_XXZ");
  }
  // The sequence's own columns and fields (issue 15: it said "header field 1", B.tx's field
  // in a file without a time column).
  ExpectInputError(sequence, "line 1", "Euler sequence");
  ExpectInputError(sequence, "line 1",
                   "in columns B.euler_XXZ_1 [deg], B.euler_XXZ_2 [deg], "
                   "B.euler_XXZ_3 [deg] (fields 5-7)");
  // Without the time column, and mixed case (XyZ): fields 4-6.
  std::string mixed;
  const std::string euler = EulerCsv(p, false, true);
  for (size_t at = 0, end; (end = euler.find('\n', at)) != std::string::npos; at = end + 1) {
    const size_t comma = euler.find(',', at);
    mixed += euler.substr(comma + 1, end - comma);
  }
  for (size_t at; (at = mixed.find("euler_XYZ")) != std::string::npos;) {
    mixed.replace(at, 9, "euler_XyZ");
  }
  ExpectInputError(mixed, "line 1", "(fields 4-6), found euler_XyZ (body 'B')");
  std::string no_unit = EulerCsv(p, false, true);
  for (size_t at; (at = no_unit.find(" [deg]")) != std::string::npos;) no_unit.erase(at, 6);
  ExpectInputError(no_unit, "line 1", "angle unit");
  std::string no_translation = QuaternionCsv(p);
  no_translation.replace(no_translation.find("B.tz"), 4, "B.tw");
  ExpectInputError(no_translation, "line 1", ".tx, .ty, .tz");
}

// Outside tester, issue 15: an extra column beside a complete group (B.qq, B.q5, a lone B.x)
// became a channel with unit "unit"; §12.3 makes it an error at the header naming the column.
TEST(PoseInput, AnExtraColumnInAPoseGroupIsAnErrorNamingIt) {
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 50, seed);
    for (const char* extra : {"B.qq", "B.q5", "B.x", "B.tw [mm]"}) {
      const std::string clean = QuaternionCsv(p);
      std::string text;
      bool header = true;
      for (size_t at = 0, end; (end = clean.find('\n', at)) != std::string::npos; at = end + 1) {
        text += clean.substr(at, end - at) + "," + (header ? extra : "0.5") + "\n";
        header = false;
      }
      ExpectInputError(text, "line 1", std::string("column ") + extra + " (header field 9)");
    }
    EXPECT_NO_THROW(Read(QuaternionCsv(p)));  // the group alone reads
  }
}

TEST(PoseInput, NexusFileWithTrajectoriesAndSegmentsGivesBoth) {
  const Poses p = Simulate({White(2e-4), White(3e-4), White(1e-4)}, White(0.05), 200, 4);
  std::string text = "Trajectories\n100\n,,Subj:M1,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n";
  for (size_t k = 0; k < p.r.size(); ++k) {
    text += std::to_string(k + 1) + ",0," + G(p.t_mm[k].x()) + "," + G(p.t_mm[k].y()) + "," +
            G(p.t_mm[k].z()) + "\n";
  }
  text += "\n" + ViconSegments(p);
  const Recording both = Read(text);
  ASSERT_EQ(both.markers.size(), 1U);
  EXPECT_EQ(both.markers[0].label, "M1");
  EXPECT_LE(MaxDifference(both, Read(ViconSegments(p))), 0.0);
  // Sections of different lengths are refused.
  std::string shorter = text.substr(0, text.rfind('\n', text.size() - 2) + 1);
  ExpectInputError(shorter, "line", "Segments rows for the Trajectories' frames 1 to 200");
}

TEST(PoseInput, RotationHelpers) {
  EXPECT_TRUE(ParseEulerSequence("ZXZ"));
  EXPECT_TRUE(ParseEulerSequence("xyz"));
  EXPECT_FALSE(ParseEulerSequence("XYY"));
  EXPECT_FALSE(ParseEulerSequence("XyZ"));
  EXPECT_FALSE(ParseEulerSequence("XY"));
  const RotationMatrix none = RotationFromQuaternion(0, 0, 0, 0);
  EXPECT_TRUE(std::isnan(none[0]));
  // A rotation written with 5 decimals (as QTM writes Rot[]) is projected onto SO(3).
  RotationMatrix m = RotationFromEuler(*ParseEulerSequence("XYZ"), 0.3, -0.2, 1.1);
  for (double& v : m) v = std::round(v * 1e5) / 1e5;
  const auto r = NearestRotation(m);
  ASSERT_TRUE(r);
  Eigen::Matrix3d e;
  for (int i = 0; i < 9; ++i) e(i / 3, i % 3) = (*r)[size_t(i)];
  EXPECT_LT((e.transpose() * e - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(e.determinant(), 1, 1e-14);
  RotationMatrix reflection{1, 0, 0, 0, 1, 0, 0, 0, -1};
  EXPECT_FALSE(NearestRotation(reflection));
}

}  // namespace
}  // namespace mocapnoise
