// Rigid bodies that turn (outside tester, issue 15): a 6DOF pose turning through +-pi and a
// marker body turning less than the markers' limit are not_static (a warning, and exit 6 under
// analyze --strict, cli_rotation_test), and their rotation vectors stay continuous through the
// half turn; a body at rest near a half turn, written as Euler angles or a helical vector whose
// numbers jump from +pi to -pi, gives its noise and nothing else; a rotation matrix that is no
// rotation in a plain CSV is reported at its own line with its columns and what is wrong.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/static_check.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 100;

std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

Recording Read(const std::string& text, bool rate = true) {
  ReadOptions o;
  if (rate) o.rate_hz = kRateHz;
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

Eigen::Matrix3d ExpMap(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  return a > 0 ? Eigen::AngleAxisd(a, phi / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

std::string QuaternionCsv(const std::vector<Eigen::Matrix3d>& r) {
  std::string s = "t_s,B.qw,B.qx,B.qy,B.qz,B.tx,B.ty,B.tz\n";
  for (size_t k = 0; k < r.size(); ++k) {
    const Eigen::Quaterniond q(r[k]);
    s += G(double(k) / kRateHz) + "," + G(q.w()) + "," + G(q.x()) + "," + G(q.y()) + "," +
         G(q.z()) + ",400,-250,1100\n";
  }
  return s;
}

// The largest distance between the rotation vectors of consecutive frames (mrad) where both
// are 2.5 to 3.8 rad from the mean, that is where Log passes the half turn; `pairs` counts them.
// (Near a whole turn the rotation is back at the mean, where its axis and so any continuous
// rotation vector swing with the noise: no bound is asked there.)
double LargestStepAtHalfTurnMrad(const Recording& rec, int* pairs) {
  const std::vector<double>&x = Column(rec, "B.rx"), &y = Column(rec, "B.ry"),
        &z = Column(rec, "B.rz");
  double worst = 0;
  *pairs = 0;
  const auto near_half_turn = [&](size_t k) {
    const double n = std::hypot(x[k], y[k], z[k]);
    return n > 2500 && n < 3800;
  };
  for (size_t k = 1; k < x.size(); ++k) {
    if (!near_half_turn(k) || !near_half_turn(k - 1)) continue;
    ++*pairs;
    worst = std::max(worst, std::hypot(x[k] - x[k - 1], y[k] - y[k - 1], z[k] - z[k - 1]));
  }
  return worst;
}

// A pose turning 1.5 rad/s about a tilted axis for 20 s (almost five turns, through +-pi ten
// times) with 0.2 mrad of white noise: not_static, named; the rotation vector moves about 15
// mrad a frame and never jumps by a turn (6283 mrad) where Log passes the half turn.
TEST(RotationMotion, TurningPoseIsNotStaticAndItsRotationVectorHasNoWrap) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    const Eigen::Vector3d axis = Eigen::Vector3d(0.2 * double(seed), -0.3, 1).normalized();
    std::vector<Eigen::Matrix3d> r;
    for (int k = 0; k < 2000; ++k) {
      const Eigen::Vector3d noise(2e-4 * rng.Normal(), 2e-4 * rng.Normal(), 2e-4 * rng.Normal());
      r.push_back(ExpMap(1.5 * k / kRateHz * axis) * ExpMap(noise));
    }
    const Recording rec = Read(QuaternionCsv(r));
    int pairs = 0;
    EXPECT_LT(LargestStepAtHalfTurnMrad(rec, &pairs), 20) << "seed " << seed;
    EXPECT_GT(pairs, 20) << "seed " << seed;  // the half turn was passed
    const StaticCheck c = CheckStatic(rec, StaticCheckOptions{});
    EXPECT_EQ(c.verdict, StaticVerdict::kNotStatic) << "seed " << seed << ": " << c.reason;
    EXPECT_EQ(c.worst_body, "B");
    EXPECT_GT(c.max_rotation_mrad, 3000) << "seed " << seed;
    EXPECT_NE(c.reason.find("body B turned"), std::string::npos) << c.reason;
    ProgressSink sink;
    AnalysisSpec spec;
    const AnalysisResult a = Analyze(rec, spec, sink);
    bool warned = false;
    for (const std::string& w : a.warnings) warned |= w.starts_with("not static: body B turned");
    EXPECT_TRUE(warned) << "seed " << seed;
    spec.static_check.allow_motion = true;
    for (const std::string& w : Analyze(rec, spec, sink).warnings) {
      EXPECT_FALSE(w.starts_with("not static")) << w;
    }
  }
}

// Four markers about 40 mm from the centroid turn 0.1 rad in 20 s: each marker moves at most
// 4 mm, under the 5 mm limit, but the body turns 100 mrad, over the 20 mrad one.
TEST(RotationMotion, MarkerBodyTurningLessThanTheMarkerLimitIsNotStatic) {
  const double shape[4][3] = {{-40, -10, 0}, {35, -15, 5}, {5, 40, -5}, {0, -15, 0}};
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Recording rec;
    rec.path = "turning.c3d";
    rec.rate_hz = kRateHz;
    rec.frames = 2000;
    rec.unit = "mm";
    Rng rng(seed);
    for (int i = 0; i < 4; ++i) {
      MarkerTrack m;
      m.label = "M" + std::to_string(i + 1);
      rec.markers.push_back(m);
    }
    for (size_t k = 0; k < rec.frames; ++k) {
      const Eigen::Matrix3d r = ExpMap(0.1 * double(k) / double(rec.frames) *
                                       Eigen::Vector3d(0.3, 1, 0.2 * double(seed)).normalized());
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector3d p = r * Eigen::Vector3d(shape[i][0], shape[i][1], shape[i][2]) +
                                  Eigen::Vector3d(500, 0, 900);
        MarkerTrack& m = rec.markers[size_t(i)];
        m.x.push_back(p.x() + 0.01 * rng.Normal());
        m.y.push_back(p.y() + 0.01 * rng.Normal());
        m.z.push_back(p.z() + 0.01 * rng.Normal());
        m.flags.push_back(kSampleValid);
      }
    }
    AnalysisSpec spec;
    spec.bodies = {{"B", {"M1", "M2", "M3", "M4"}}};
    ProgressSink sink;
    const AnalysisResult a = Analyze(rec, spec, sink);
    const StaticCheck& c = a.static_check;
    EXPECT_LT(c.max_displacement_mm, 5) << "seed " << seed;
    EXPECT_EQ(c.verdict, StaticVerdict::kNotStatic) << "seed " << seed << ": " << c.reason;
    EXPECT_EQ(c.worst_body, "B");
    EXPECT_NEAR(c.max_rotation_mrad, 100, 10) << "seed " << seed;
    ASSERT_EQ(c.bodies.size(), 1U);
    EXPECT_GT(c.bodies[0].moved_to_frame, c.bodies[0].moved_from_frame);
  }
}

// At rest half a turn about z from the lab (R0 = Rz(pi - 1 mrad)) with 1 mrad of white noise:
// the Euler angle about z jumps between +180 and -180 deg, a helical vector between (0, 0, pi)
// and (0, 0, -pi). Both give the quaternion file's channels, the noise itself (centred), static.
TEST(RotationMotion, BodyAtRestNearAHalfTurnInEulerOrHelicalColumnsGivesItsNoise) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    const Eigen::Matrix3d r0 = ExpMap(Eigen::Vector3d(0, 0, M_PI - 1e-3));
    std::vector<Eigen::Matrix3d> r;
    std::vector<Eigen::Vector3d> n;
    for (int k = 0; k < 1500; ++k) {
      n.emplace_back(1e-3 * rng.Normal(), 1e-3 * rng.Normal(), 1e-3 * rng.Normal());
      r.push_back(r0 * ExpMap(n.back()));
    }
    // Intrinsic XYZ (R = Rx(a) Ry(b) Rz(c)), decomposed by its closed form (Diebel 2006 eq. 287).
    std::string euler =
        "t_s,B.tx,B.ty,B.tz,B.euler_XYZ_1 [deg],B.euler_XYZ_2 [deg],"
        "B.euler_XYZ_3 [deg]\n";
    std::string helical =
        "Segments\n100\n,,Subj:B,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
        ",,deg,deg,deg,mm,mm,mm\n";
    int positive = 0, negative = 0;
    for (size_t k = 0; k < r.size(); ++k) {
      const Eigen::Matrix3d& m = r[k];
      const double c = std::atan2(-m(0, 1), m(0, 0)) * 180 / M_PI;
      (c > 0 ? positive : negative) += 1;
      euler += G(double(k) / kRateHz) + ",400,-250,1100," +
               G(std::atan2(-m(1, 2), m(2, 2)) * 180 / M_PI) + "," +
               G(std::asin(m(0, 2)) * 180 / M_PI) + "," + G(c) + "\n";
      const Eigen::AngleAxisd aa(m);
      const Eigen::Vector3d h = aa.angle() * 180 / M_PI * aa.axis();
      helical += std::to_string(k + 1) + ",0," + G(h.x()) + "," + G(h.y()) + "," + G(h.z()) +
                 ",400,-250,1100\n";
    }
    ASSERT_GT(positive, 100);  // the numbers do cross the half turn
    ASSERT_GT(negative, 100);
    const Recording q = Read(QuaternionCsv(r));
    for (const auto& [what, text] : {std::pair{"euler", euler}, std::pair{"helical", helical}}) {
      const Recording rec = Read(text);
      for (const char* axis : {"B.rx", "B.ry", "B.rz"}) {
        const std::vector<double>&a = Column(rec, axis), &b = Column(q, axis);
        ASSERT_EQ(a.size(), b.size());
        double worst = 0;
        for (size_t k = 0; k < a.size(); ++k) worst = std::max(worst, std::abs(a[k] - b[k]));
        EXPECT_LT(worst, 1e-9) << what << " " << axis << " seed " << seed;
      }
      EXPECT_EQ(CheckStatic(rec, StaticCheckOptions{}).verdict, StaticVerdict::kStatic) << what;
    }
    // The channels are the noise (mrad) minus its mean, to first order in 1 mrad: 1e-3 of it.
    for (int a = 0; a < 3; ++a) {
      const std::vector<double>& phi = Column(q, a == 0 ? "B.rx" : a == 1 ? "B.ry" : "B.rz");
      double mean = 0;
      for (const Eigen::Vector3d& v : n) mean += v(a) / double(n.size());
      double worst = 0;
      for (size_t k = 0; k < phi.size(); ++k) {
        worst = std::max(worst, std::abs(phi[k] - 1000 * (n[k](a) - mean)));
      }
      EXPECT_LT(worst, 0.02) << "axis " << a << " seed " << seed;
    }
  }
}

// The same body at rest near the half turn, sampled at irregular times about 250 times a second
// (0.4 frame apart, each up to 0.15 frame off) with --resample 100: every cell holds two or
// three samples, and cell means and bridges are taken of Euler
// angles made continuous across +-180 deg and of quaternions put on one side (q and -q), so the
// channels stay the noise (1 mrad) instead of the mean of 179.9 and -179.9 deg (0 deg) or of q
// and -q (no rotation at all).
TEST(RotationMotion, ResampledEulerAnglesAndFlippedQuaternionsStayRotations) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    Rng rng(seed);
    const Eigen::Matrix3d r0 = ExpMap(Eigen::Vector3d(0, 0, M_PI - 1e-3));
    std::string euler =
        "t_s,B.tx,B.ty,B.tz,B.euler_XYZ_1 [deg],B.euler_XYZ_2 [deg],"
        "B.euler_XYZ_3 [deg]\n";
    std::string quaternion = "t_s,B.qw,B.qx,B.qy,B.qz,B.tx,B.ty,B.tz\n";
    for (int k = 0; k < 3750; ++k) {
      const Eigen::Matrix3d m =
          r0 *
          ExpMap(Eigen::Vector3d(1e-3 * rng.Normal(), 1e-3 * rng.Normal(), 1e-3 * rng.Normal()));
      const std::string t = G((0.4 * k + 0.3 * (rng.Uniform() - 0.5)) / kRateHz);
      euler += t + ",400,-250,1100," + G(std::atan2(-m(1, 2), m(2, 2)) * 180 / M_PI) + "," +
               G(std::asin(m(0, 2)) * 180 / M_PI) + "," +
               G(std::atan2(-m(0, 1), m(0, 0)) * 180 / M_PI) + "\n";
      Eigen::Quaterniond q(m);
      if (rng.Uniform() < 0.5) q.coeffs() = -q.coeffs();
      quaternion += t + "," + G(q.w()) + "," + G(q.x()) + "," + G(q.y()) + "," + G(q.z()) +
                    ",400,-250,1100\n";
    }
    ReadOptions o;
    o.resample_hz = kRateHz;
    for (const auto& [what, text] :
         {std::pair{"euler", euler}, std::pair{"quaternion", quaternion}}) {
      const Recording rec = ReadCsv(text, "poses.csv", o);
      double worst = 0;
      for (const char* axis : {"B.rx", "B.ry", "B.rz"}) {
        for (double v : Column(rec, axis)) {
          if (std::isfinite(v)) worst = std::max(worst, std::abs(v));
        }
      }
      EXPECT_LT(worst, 8) << what << " seed " << seed;  // mrad: 1 mrad noise, block means
      EXPECT_EQ(CheckStatic(rec, StaticCheckOptions{}).verdict, StaticVerdict::kStatic) << what;
    }
  }
}

std::string MatrixCsv(const std::string& bad_row, int bad_at) {
  std::string s = "# poses of body B\n\nt_s,B.tx,B.ty,B.tz";
  for (int i = 1; i <= 3; ++i) {
    for (int j = 1; j <= 3; ++j) s += ",B.R" + std::to_string(i) + std::to_string(j);
  }
  s += "\n";
  for (int k = 0; k < 20; ++k) {
    if (k == 4) s += "# a comment inside the data\n";
    if (k == 6) continue;  // a missing time sample: a gap on the grid
    s += G(k / kRateHz) + ",1,2,3," + (k == bad_at ? bad_row : "1,0,0,0,1,0,0,0,1") + "\n";
  }
  return s;
}

std::string ErrorOf(const std::string& text) {
  try {
    Read(text, false);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// Lines: 1 comment, 2 blank, 3 header, 4-7 frames 0-3, 8 comment, 9 frame 4, 10 frame 5,
// frame 6 missing, 11 frame 7, ..., 11 + (k - 7) for frame k >= 7.
TEST(RotationMotion, BadRotationMatrixIsReportedAtItsLineWithColumnsAndDefect) {
  const std::string scaled = ErrorOf(MatrixCsv("1.3,0,0,0,1.3,0,0,0,1.3", 12));
  EXPECT_NE(scaled.find("poses.csv: line 16: "), std::string::npos) << scaled;
  EXPECT_NE(scaled.find("B.R11, B.R12"), std::string::npos) << scaled;
  EXPECT_NE(scaled.find("B.R33 (fields 5-13)"), std::string::npos) << scaled;
  EXPECT_NE(scaled.find("not orthonormal: largest |R^T R - I| entry 0.69"), std::string::npos)
      << scaled;
  const std::string mirror = ErrorOf(MatrixCsv("1,0,0,0,1,0,0,0,-1", 5));
  EXPECT_NE(mirror.find("poses.csv: line 10: "), std::string::npos) << mirror;
  EXPECT_NE(mirror.find("determinant -1: a reflection, not a rotation"), std::string::npos)
      << mirror;
  const std::string partial = ErrorOf(MatrixCsv("1,0,0,0,1,0,0,0,", 2));
  EXPECT_NE(partial.find("poses.csv: line 6: "), std::string::npos) << partial;
  EXPECT_NE(partial.find("B.R33 is empty or NaN while the others are numbers"), std::string::npos)
      << partial;
  // An empty matrix is a frame without a pose, not an error.
  const Recording gap = Read(MatrixCsv(",,,,,,,,", 9), false);
  EXPECT_TRUE(std::isnan(Column(gap, "B.rx").at(9)));
  EXPECT_FALSE(std::isnan(Column(gap, "B.rx").at(10)));
}

}  // namespace
}  // namespace mocapnoise
