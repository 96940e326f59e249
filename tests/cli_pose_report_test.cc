// The outside tester's findings on issue 15 where the output is the point: bodies[] for 6DOF
// inputs, TDEV in unit·s (CSV, text summary, noisemap), --resample of Euler angles near gimbal
// lock averaged as rotations, the warning for marker columns without a unit, the origin's move
// on the static-check line, and the messages for --body without markers and a noisemap tau
// longer than the recording.

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "mocapnoise/simulate.h"
#include "support/run_cli.h"

namespace mocapnoise {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::RunCli;

std::string WriteText(const std::string& name, const std::string& text) {
  fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_pose_report_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

// Quaternion columns of body B at 100 Hz, 0.2 mrad white rotation noise, origin 0.02 mm noise
// at (400, 20, 900) mm, plus `slide_mm` along x over the recording.
std::string PoseCsv(uint64_t seed, double slide_mm = 0, int frames = 2000) {
  Rng rng(seed);
  std::string s = "t_s,B.qw,B.qx,B.qy,B.qz,B.tx,B.ty,B.tz\n";
  char row[300];
  for (int k = 0; k < frames; ++k) {
    const Eigen::Vector3d noise(2e-4 * rng.Normal(), 2e-4 * rng.Normal(), 2e-4 * rng.Normal());
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()) *
                               Eigen::AngleAxisd(noise.norm(), noise.normalized()));
    std::snprintf(row, sizeof row, "%.2f,%.12f,%.12f,%.12f,%.12f,%.4f,%.4f,%.4f\n", k / 100.0,
                  q.w(), q.x(), q.y(), q.z(), 400 + slide_mm * k / frames + 0.02 * rng.Normal(),
                  20 + 0.02 * rng.Normal(), 900 + 0.02 * rng.Normal());
    s += row;
  }
  return s;
}

// Three static markers P1..P3 at 100 Hz, 0.05 mm white noise; `unit` after each header.
std::string MarkerCsv(uint64_t seed, const std::string& unit, int frames = 2000) {
  Rng rng(seed);
  std::string s = "t_s";
  for (int i = 1; i <= 3; ++i) {
    for (const char* axis : {".x", ".y", ".z"}) s += ",P" + std::to_string(i) + axis + unit;
  }
  s += "\n";
  char cell[64];
  for (int k = 0; k < frames; ++k) {
    std::snprintf(cell, sizeof cell, "%.2f", k / 100.0);
    s += cell;
    for (int i = 1; i <= 3; ++i) {
      std::snprintf(cell, sizeof cell, ",%.5f,%.5f,%.5f", 300.0 * i + 0.05 * rng.Normal(),
                    100 + 0.05 * rng.Normal(), 15 + 0.05 * rng.Normal());
      s += cell;
    }
    s += "\n";
  }
  return s;
}

TEST(CliPoseReport, BodiesListsTheBodiesOfA6dofInput) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const std::string path = WriteText("pose.csv", PoseCsv(seed));
    const CliRun r = RunCli("analyze " + path + " --taus m:1,10 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_TRUE(j.contains("bodies")) << r.out.substr(0, 400);
    ASSERT_EQ(j["bodies"].size(), 1U);
    const auto& b = j["bodies"][0];
    EXPECT_EQ(b["name"], "B");
    EXPECT_TRUE(b["fit_rms_mm"].is_null());
    EXPECT_TRUE(b["markers"].empty());
    EXPECT_EQ(b["fitted_frames"], 2000);
    EXPECT_EQ(b["channels"].size(), 6U);  // no B.fit_rms
    EXPECT_NEAR(b["mean_origin_mm"][0].get<double>(), 400, 0.01);
    EXPECT_NEAR(b["mean_origin_mm"][2].get<double>(), 900, 0.01);
    const Eigen::Matrix3d truth =
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    for (int i = 0; i < 9; ++i) {
      EXPECT_NEAR(b["mean_rotation"][size_t(i)].get<double>(), truth(i / 3, i % 3), 1e-4) << i;
    }
    const CliRun text = RunCli("analyze " + path + " --taus m:1");
    EXPECT_NE(text.out.find("body B: 2000 frames with a pose (6DOF input"), std::string::npos)
        << text.out;
  }
}

TEST(CliPoseReport, TdevIsInUnitSecondsInCsvSummaryAndNoisemap) {
  const std::string pose = WriteText("pose_tdev.csv", PoseCsv(4));
  const CliRun csv = RunCli("analyze " + pose + " --taus m:1,10 --estimator oadev,tdev --csv");
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  std::istringstream rows(csv.out);
  int tdev_rows = 0, oadev_rows = 0;
  for (std::string line; std::getline(rows, line) && !line.empty();) {
    const bool rotation = line.starts_with("B.r"), tdev = line.find(",tdev,") != std::string::npos;
    if (line.find(",oadev,") != std::string::npos) {
      ++oadev_rows;
      EXPECT_TRUE(line.ends_with(rotation ? ",mrad" : ",mm")) << line;
    }
    if (tdev) {
      ++tdev_rows;
      EXPECT_TRUE(line.ends_with(rotation ? ",mrad·s" : ",mm·s")) << line;
    }
  }
  EXPECT_EQ(tdev_rows, 12);
  EXPECT_EQ(oadev_rows, 12);
  // With TDEV alone, the per-frame figure is the ADEV at one frame, sqrt(3) TDEV / tau0: 0.2
  // mrad for the white rotation noise, not TDEV's 1.2e-3 mrad·s.
  const CliRun text = RunCli("analyze " + pose + " --taus m:1,10 --estimator tdev");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_EQ(text.out.find("tdev at one frame"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("(adev at one frame, sqrt(3) tdev / tau0)"), std::string::npos)
      << text.out;
  const size_t at = text.out.find("\nB.rx");
  ASSERT_NE(at, std::string::npos);
  double noise = 0;
  ASSERT_EQ(std::sscanf(text.out.c_str() + text.out.find("noise ", at), "noise %lf", &noise), 1);
  EXPECT_NEAR(noise, 0.2, 0.02) << text.out.substr(at, 300);
  const size_t best = text.out.find("best averaging time", at);
  ASSERT_NE(best, std::string::npos);
  EXPECT_NE(text.out.substr(best, 60).find("mrad·s (tdev)"), std::string::npos)
      << text.out.substr(best, 80);
  // Markers too: noisemap's table header, spread line and JSON unit.
  const std::string markers = WriteText("markers_tdev.csv", MarkerCsv(5, " [mm]"));
  const CliRun map = RunCli("noisemap " + markers + " --at tau0,0.1 --estimator tdev");
  ASSERT_EQ(map.exit_code, 0) << map.err;
  EXPECT_NE(map.out.find("tdev (mm·s)"), std::string::npos) << map.out;
  EXPECT_NE(map.out.find(" mm·s (x"), std::string::npos) << map.out;
  const CliRun map_json = RunCli("noisemap " + markers + " --at tau0 --estimator tdev --json");
  ASSERT_EQ(map_json.exit_code, 0) << map_json.err;
  EXPECT_EQ(nlohmann::json::parse(map_json.out)["unit"], "mm·s");
  const CliRun map_oadev = RunCli("noisemap " + markers + " --at tau0 --json");
  EXPECT_EQ(nlohmann::json::parse(map_oadev.out)["unit"], "mm");
}

// R = Rx(a) Ry(b) Rz(c): b = asin R02, a = atan2(-R12, R22), c = atan2(-R01, R00) (Diebel 2006
// eq. 287 ff.), in degrees.
Eigen::Vector3d EulerXyzDeg(const Eigen::Matrix3d& r) {
  return Eigen::Vector3d(std::atan2(-r(1, 2), r(2, 2)), std::asin(std::clamp(r(0, 2), -1.0, 1.0)),
                         std::atan2(-r(0, 1), r(0, 0))) *
         180 / M_PI;
}

// The same poses as matrix and as intrinsic XYZ Euler columns, the middle angle 90 deg (the
// tester's --R0 0,1.5707,0), white 0.5 mrad per axis, 120 Hz with times jittered by +-0.4
// frame: `analyze --resample 120` must give the same rotation ADEV from both.
TEST(CliPoseReport, ResampledEulerAnglesNearGimbalLockAverageAsRotations) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Rng rng(seed);
    std::string matrix = "t_s,B.tx,B.ty,B.tz";
    for (int i = 1; i <= 3; ++i) {
      for (int j = 1; j <= 3; ++j) matrix += ",B.R" + std::to_string(i) + std::to_string(j);
    }
    std::string euler =
        "t_s,B.tx,B.ty,B.tz,B.euler_XYZ_1 [deg],B.euler_XYZ_2 [deg],B.euler_XYZ_3 [deg]";
    matrix += "\n";
    euler += "\n";
    const Eigen::Matrix3d r0 =
        Eigen::AngleAxisd(1.5707, Eigen::Vector3d::UnitY()).toRotationMatrix();
    char cell[80];
    for (int k = 0; k < 7200; ++k) {
      const Eigen::Vector3d n(5e-4 * rng.Normal(), 5e-4 * rng.Normal(), 5e-4 * rng.Normal());
      const Eigen::Matrix3d r = r0 * Eigen::AngleAxisd(n.norm(), n.normalized()).toRotationMatrix();
      std::snprintf(cell, sizeof cell, "%.6f,500,300,1000",
                    (k + 0.8 * (rng.Uniform() - 0.5)) / 120);
      matrix += cell;
      euler += cell;
      for (int i = 0; i < 9; ++i) {
        std::snprintf(cell, sizeof cell, ",%.12f", r(i / 3, i % 3));
        matrix += cell;
      }
      const Eigen::Vector3d e = EulerXyzDeg(r);
      for (int i = 0; i < 3; ++i) {
        std::snprintf(cell, sizeof cell, ",%.10f", e(i));
        euler += cell;
      }
      matrix += "\n";
      euler += "\n";
    }
    const std::string args = " --resample 120 --channels B.rx,B.ry,B.rz --taus m:1 --json";
    const CliRun m = RunCli("analyze " + WriteText("gm.csv", matrix) + args);
    const CliRun e = RunCli("analyze " + WriteText("ge.csv", euler) + args);
    ASSERT_EQ(m.exit_code, 0) << m.err;
    ASSERT_EQ(e.exit_code, 0) << e.err;
    const auto jm = nlohmann::json::parse(m.out), je = nlohmann::json::parse(e.out);
    for (size_t c = 0; c < 3; ++c) {
      const double dm = jm["channels"][c]["curves"].begin().value()[0]["dev"].get<double>();
      const double de = je["channels"][c]["curves"].begin().value()[0]["dev"].get<double>();
      EXPECT_NEAR(de / dm, 1.0, 1e-3) << "seed " << seed << " channel " << c;
    }
  }
}

TEST(CliPoseReport, MarkerColumnsWithoutAUnitAreTakenAsMmWithAWarning) {
  const std::string bare = WriteText("bare.csv", MarkerCsv(6, ""));
  const CliRun r = RunCli("analyze " + bare + " --taus m:1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto w = nlohmann::json::parse(r.out)["warnings"].dump();
  EXPECT_NE(w.find("marker columns P1.x, .y, .z and 2 more marker(s) name no unit, taken as mm"),
            std::string::npos)
      << w;
  for (const std::string& quiet : {std::string(" --unit mm"), std::string()}) {
    const std::string path = quiet.empty() ? WriteText("unit.csv", MarkerCsv(6, " [mm]")) : bare;
    const CliRun q = RunCli("analyze " + path + " --taus m:1 --json" + quiet);
    ASSERT_EQ(q.exit_code, 0) << q.err;
    EXPECT_EQ(nlohmann::json::parse(q.out)["warnings"].dump().find("no unit"), std::string::npos);
  }
}

TEST(CliPoseReport, StaticCheckLineNamesTheOriginMove) {
  const CliRun r = RunCli("analyze " + WriteText("slide.csv", PoseCsv(7, 8.0)) + " --taus m:1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const size_t at = r.out.find("static check: not_static");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
  EXPECT_NE(line.find("largest turn "), std::string::npos) << line;
  EXPECT_NE(line.find("largest origin move 7."), std::string::npos) << line;
  EXPECT_NE(line.find(" mm (B, limit "), std::string::npos) << line;
}

TEST(CliPoseReport, MessagesForBodyWithoutMarkersAndATauTooLong) {
  const CliRun body =
      RunCli("analyze " + WriteText("nobody.csv", PoseCsv(8)) + " --body X=A1,A2,A3 --taus m:1");
  EXPECT_EQ(body.exit_code, 2);
  EXPECT_NE(body.err.find("this file has no markers"), std::string::npos) << body.err;
  EXPECT_EQ(body.err.find("known: )"), std::string::npos) << body.err;
  // 60 s at 100 Hz: oadev reaches 15 s (Nx/4).
  const std::string markers = WriteText("minute.csv", MarkerCsv(9, " [mm]", 6000));
  const CliRun map = RunCli("noisemap " + markers + " --at tau0,1000");
  EXPECT_EQ(map.exit_code, 2);
  EXPECT_NE(map.err.find("--at 1000 s, longer than this recording allows"), std::string::npos)
      << map.err;
  EXPECT_NE(map.err.find("--at taus up to 15 s"), std::string::npos) << map.err;
  EXPECT_EQ(RunCli("noisemap " + markers + " --at tau0,15").exit_code, 0);
}

}  // namespace
}  // namespace mocapnoise
