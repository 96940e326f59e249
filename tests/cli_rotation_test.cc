// The outside tester's findings on issue 15 as a script meets them: a turning 6DOF body makes
// `analyze --strict` exit 6 (as moving markers do) and `--allow-motion` or a wider
// `--static-limit-mrad` lets it pass; `noisemap` takes `--allow-motion`, `--static-limit` and
// `--strict` with analyze's meaning; the `--csv` curve rows carry the channel's unit.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "mocapnoise/simulate.h"
#include "support/refdata.h"
#include "support/run_cli.h"

namespace mocapnoise {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::RunCli;

fs::path Dir() {
  fs::path dir = fs::temp_directory_path() / ("mocapnoise_rotation_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string WriteText(const std::string& name, const std::string& text) {
  std::string path = (Dir() / name).string();
  std::ofstream(path) << text;
  return path;
}

// Quaternion columns of body B (100 Hz, 2000 frames, 0.2 mrad white noise), turning
// `turn_rad` about z over the recording.
std::string PoseCsv(double turn_rad, uint64_t seed) {
  Rng rng(seed);
  std::string s = "t_s,B.qw,B.qx,B.qy,B.qz,B.tx,B.ty,B.tz\n";
  char row[300];
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d noise(2e-4 * rng.Normal(), 2e-4 * rng.Normal(), 2e-4 * rng.Normal());
    const Eigen::Quaterniond q(Eigen::AngleAxisd(turn_rad * k / 2000.0, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(noise.norm(), noise.normalized()));
    std::snprintf(row, sizeof row, "%.2f,%.12f,%.12f,%.12f,%.12f,%.4f,%.4f,%.4f\n", k / 100.0,
                  q.w(), q.x(), q.y(), q.z(), 400 + 0.02 * rng.Normal(), 20 + 0.02 * rng.Normal(),
                  900 + 0.02 * rng.Normal());
    s += row;
  }
  return s;
}

TEST(CliRotation, TurningPoseFailsStrictWithExitSixLikeMovingMarkers) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const std::string turning = WriteText("turning.csv", PoseCsv(0.5, seed));
    const CliRun plain = RunCli("analyze " + turning + " --taus m:1,10");
    EXPECT_EQ(plain.exit_code, 0) << plain.err;
    EXPECT_NE(plain.out.find("warning: not static: body B turned"), std::string::npos) << plain.out;
    EXPECT_NE(plain.out.find("largest turn "), std::string::npos) << plain.out;
    EXPECT_NE(plain.out.find(" mrad (B, limit 20 mrad)"), std::string::npos) << plain.out;
    const CliRun strict = RunCli("analyze " + turning + " --taus m:1,10 --strict --json");
    EXPECT_EQ(strict.exit_code, 6) << strict.err;
    EXPECT_NE(strict.err.find("exit 6: not static: body B turned"), std::string::npos)
        << strict.err;
    const auto j = nlohmann::json::parse(strict.out);
    EXPECT_EQ(j["static_check"]["verdict"], "not_static");
    EXPECT_EQ(j["static_check"]["worst_body"], "B");
    EXPECT_NEAR(j["static_check"]["max_rotation_mrad"].get<double>(), 500, 25);
    EXPECT_EQ(j["static_check"]["bodies"][0]["name"], "B");
    EXPECT_EQ(RunCli("analyze " + turning + " --taus m:1 --strict --allow-motion").exit_code, 0);
    EXPECT_EQ(
        RunCli("analyze " + turning + " --taus m:1 --strict --static-limit-mrad 600").exit_code, 0);
    const std::string still = WriteText("still.csv", PoseCsv(0, seed));
    const CliRun s = RunCli("analyze " + still + " --taus m:1 --strict --json");
    EXPECT_EQ(s.exit_code, 0) << s.err;
    EXPECT_EQ(nlohmann::json::parse(s.out)["static_check"]["verdict"], "static");
  }
  const CliRun bad =
      RunCli("analyze " + WriteText("still.csv", PoseCsv(0, 1)) + " --static-limit-mrad -1");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--static-limit-mrad"), std::string::npos) << bad.err;
}

// Six markers on a floor (100 Hz, 20 s); P6 slides 30 mm along x when `moving`, and P7 is
// added with no valid sample when `dead`.
std::string FloorCsv(bool moving, bool dead) {
  Rng rng(3);
  const int markers = dead ? 7 : 6;
  std::string s = "t_s";
  for (int i = 1; i <= markers; ++i) {
    for (const char* axis : {".x", ".y", ".z"}) s += ",P" + std::to_string(i) + axis;
  }
  s += "\n";
  char cell[64];
  for (int k = 0; k < 2000; ++k) {
    std::snprintf(cell, sizeof cell, "%.2f", k / 100.0);
    s += cell;
    for (int i = 1; i <= 6; ++i) {
      const double sigma = 0.01 * i;
      const double slide = moving && i == 6 ? 30.0 * k / 2000 : 0;
      const int column = i % 3, row = i / 3;  // on a 1 m grid
      std::snprintf(cell, sizeof cell, ",%.5f,%.5f,%.5f",
                    1000.0 * column + slide + sigma * rng.Normal(),
                    1000.0 * row + sigma * rng.Normal(), 15 + sigma * rng.Normal());
      s += cell;
    }
    if (dead) s += ",,,";
    s += "\n";
  }
  return s;
}

TEST(CliRotation, NoisemapTakesAllowMotionStaticLimitAndStrict) {
  const std::string moving = WriteText("moving_floor.csv", FloorCsv(true, false));
  const CliRun plain = RunCli("noisemap " + moving + " --at tau0 --json");
  EXPECT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.err.find("not static: marker P6 moved"), std::string::npos) << plain.err;
  EXPECT_NE(plain.err.find("--allow-motion"), std::string::npos) << plain.err;
  const auto j = nlohmann::json::parse(plain.out);
  ASSERT_EQ(j["static_checks"].size(), 1U);
  EXPECT_EQ(j["static_checks"][0]["verdict"], "not_static");
  EXPECT_EQ(j["static_checks"][0]["worst_marker"], "P6");
  const CliRun strict = RunCli("noisemap " + moving + " --at tau0 --strict");
  EXPECT_EQ(strict.exit_code, 6) << strict.err;
  EXPECT_NE(strict.err.find("exit 6: not static: marker P6 moved"), std::string::npos)
      << strict.err;
  EXPECT_NE(strict.out.find("worst place"), std::string::npos) << strict.out;  // still printed
  const CliRun allowed = RunCli("noisemap " + moving + " --at tau0 --strict --allow-motion");
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_EQ(allowed.err.find("not static"), std::string::npos) << allowed.err;
  EXPECT_EQ(RunCli("noisemap " + moving + " --at tau0 --strict --static-limit 50").exit_code, 0);
  const std::string still = WriteText("still_floor.csv", FloorCsv(false, false));
  EXPECT_EQ(RunCli("noisemap " + still + " --at tau0 --strict").exit_code, 0);
  // A marker with no valid frame is left out of the map: --strict exits 7, as analyze does for
  // a channel not analysed in full.
  const std::string dead = WriteText("dead_floor.csv", FloorCsv(false, true));
  EXPECT_EQ(RunCli("noisemap " + dead + " --at tau0").exit_code, 0);
  const CliRun partial = RunCli("noisemap " + dead + " --at tau0 --strict");
  EXPECT_EQ(partial.exit_code, 7) << partial.err;
  EXPECT_NE(partial.err.find("marker P7 has no valid frame"), std::string::npos) << partial.err;
  const CliRun limit = RunCli("noisemap " + still + " --at tau0 --static-limit 0");
  EXPECT_EQ(limit.exit_code, 2) << limit.err;
  EXPECT_NE(limit.err.find("--static-limit"), std::string::npos) << limit.err;
}

// The curve rows' last field is the channel's unit: mrad for a body's orientation, mm for its
// origin and for marker positions, the same column as in analyze --csv of positions.
TEST(CliRotation, CsvCurveRowsCarryTheUnit) {
  const std::string poses = WriteText("still.csv", PoseCsv(0, 2));
  const CliRun r = RunCli("analyze " + poses + " --taus m:1,10 --csv");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit\n", 0), 0U)
      << r.out.substr(0, 200);
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  int rx = 0, tx = 0;
  while (std::getline(in, line) && !line.empty()) {
    if (line.starts_with("B.rx,")) rx += line.ends_with(",mrad") ? 1 : -100;
    if (line.starts_with("B.tx,")) tx += line.ends_with(",mm") ? 1 : -100;
  }
  EXPECT_EQ(rx, 2) << r.out;
  EXPECT_EQ(tx, 2) << r.out;
  const std::string floor = WriteText("still_floor.csv", FloorCsv(false, false));
  const CliRun m = RunCli("analyze " + floor + " --channels P1.x --taus m:1 --csv");
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(m.out.find("\nP1.x,oadev,1,0.01,"), std::string::npos) << m.out;
  EXPECT_NE(m.out.find(",mm\n"), std::string::npos) << m.out;
}

}  // namespace
}  // namespace mocapnoise
