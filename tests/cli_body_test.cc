// `analyze --body` as a script uses it (issue 15 acceptance 5): the seven channels with their
// units and the body block in the JSON, and bad bodies exiting 2 with a message naming what is
// wrong and nothing on stdout.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mocapnoise/io.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/simulate_body.h"
#include "support/refdata.h"
#include "support/run_cli.h"

namespace mocapnoise {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::RunCli;

// A static 4-marker body with white rotation and marker noise, written as a float C3D; with
// `collinear`, marker M3 sits on the line through M1 and M2.
std::string BodyFile(const std::string& name, bool collinear) {
  RigidBodySimulation sim;
  sim.shape_mm = {{-60, -20, 0}, {70, -10, 5}, {10, 55, -8}, {-15, 5, 40}};
  for (NoiseModel& m : sim.rotation) m.h_0 = 2 * 1e-8 / 120;
  sim.marker_noise_mm = 0.01;
  sim.frames = 3000;
  Recording rec = SimulateRigidBody(sim);
  if (collinear) {
    MarkerTrack& a = rec.markers[0];
    MarkerTrack& b = rec.markers[1];
    MarkerTrack& c = rec.markers[2];
    for (size_t k = 0; k < rec.frames; ++k) {
      c.x[k] = 2 * b.x[k] - a.x[k];
      c.y[k] = 2 * b.y[k] - a.y[k];
      c.z[k] = 2 * b.z[k] - a.z[k];
    }
  }
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_body_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string path = (dir / name).string();
  WriteC3d(rec, path);
  return path;
}

TEST(CliBody, SevenChannelsWithUnitsAndTheBodyBlock) {
  const std::string file = BodyFile("body.c3d", false);
  const CliRun r = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["channels"].size(), 7U);  // without --channels only the body's channels
  const char* names[] = {"B.rx", "B.ry", "B.rz", "B.tx", "B.ty", "B.tz", "B.fit_rms"};
  for (size_t c = 0; c < 7; ++c) {
    EXPECT_EQ(j["channels"][c]["name"], names[c]);
    EXPECT_EQ(j["channels"][c]["unit"], c < 3 ? "mrad" : "mm");
    EXPECT_EQ(j["channels"][c]["valid"], 3000);
  }
  ASSERT_EQ(j["bodies"].size(), 1U);
  EXPECT_EQ(j["bodies"][0]["fitted_frames"], 3000);
  EXPECT_EQ(j["bodies"][0]["shape_mm"].size(), 4U);
  // A body's name in --channels means its seven, beside a marker's axes.
  const CliRun both = RunCli("analyze " + file + " --body B=M1,M2,M3 --channels B,M4.x --json");
  ASSERT_EQ(both.exit_code, 0) << both.err;
  EXPECT_EQ(nlohmann::json::parse(both.out)["channels"].size(), 8U);
  // The table names the unit.
  const CliRun table = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --channels B.rx");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("B.rx  [mrad"), std::string::npos) << table.out;
  // TDEV is in mrad·s: its column and the JSON's curve_units say so (outside tester).
  const CliRun tdev =
      RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --channels B.rx --estimator oadev,tdev");
  ASSERT_EQ(tdev.exit_code, 0) << tdev.err;
  EXPECT_NE(tdev.out.find("tdev (mrad·s)"), std::string::npos) << tdev.out;
  EXPECT_EQ(tdev.out.find("oadev (mrad)"), std::string::npos) << tdev.out;
  const CliRun tdev_json = RunCli("analyze " + file +
                                  " --body B=M1,M2,M3,M4 --channels B.rx,B.tx "
                                  "--estimator oadev,tdev --json");
  ASSERT_EQ(tdev_json.exit_code, 0) << tdev_json.err;
  const auto units = nlohmann::json::parse(tdev_json.out)["channels"];
  EXPECT_EQ(units[0]["curve_units"], (nlohmann::json{{"oadev", "mrad"}, {"tdev", "mrad·s"}}));
  EXPECT_EQ(units[1]["curve_units"], (nlohmann::json{{"oadev", "mm"}, {"tdev", "mm·s"}}));
}

// Issue 15, outside tester: frames fitted on a thin subset of a body's markers. The table
// prints a line per reduced set with its gain and the warning, and --body-min-markers
// makes those frames gaps (the table says how many).
TEST(CliBody, ThinSubsetFramesAreReportedAndCanBeGaps) {
  RigidBodySimulation sim;
  sim.shape_mm = {{-50, -15, 0}, {50, -15, 0}, {0, -12, 1}, {0, 45, 8}};
  sim.marker_noise_mm = 0.05;
  sim.frames = 3000;
  Recording rec = SimulateRigidBody(sim);
  MarkerTrack& m4 = rec.markers[3];
  for (size_t k = 0; k < rec.frames; ++k) {
    if (k % 100 >= 10) continue;  // hidden 10 frames in 100
    m4.x[k] = m4.y[k] = m4.z[k] = NAN;
    m4.flags[k] = 0;
  }
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_body_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string file = (dir / "thin.c3d").string();
  WriteC3d(rec, file);
  const CliRun table = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --channels B.rx");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("body B: 3000 frames fitted (300 partial)"), std::string::npos)
      << table.out;
  EXPECT_NE(table.out.find("  300 frames fitted with M1,M2,M3: noise times that with all "
                           "markers: orientation about x, y, z "),
            std::string::npos)
      << table.out;
  EXPECT_NE(table.out.find(" (measured); origin "), std::string::npos) << table.out;
  EXPECT_NE(
      table.out.find("warning: B: 300 frames (10.0 %) are fitted with fewer than its 4 markers; "
                     "with only M1,M2,M3 the orientation about x is"),
      std::string::npos)
      << table.out;
  const CliRun gaps =
      RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --body-min-markers all --channels B.rx");
  ASSERT_EQ(gaps.exit_code, 0) << gaps.err;
  EXPECT_NE(gaps.out.find("  300 frames with fewer than 4 markers are gaps (--body-min-markers)"),
            std::string::npos)
      << gaps.out;
  EXPECT_NE(gaps.out.find("2700/3000 valid"), std::string::npos) << gaps.out;
  EXPECT_EQ(gaps.out.find("with only M1,M2,M3"), std::string::npos) << gaps.out;
  const CliRun bad = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --body-min-markers 2");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--body-min-markers '2': expected a number of markers from 3 to 64"),
            std::string::npos)
      << bad.err;
  EXPECT_EQ(bad.out, "");
}

// Outside tester, issue 15: README's reading guide gives fit_rms about sigma*sqrt((3n - 6)/n),
// but only its ADEV was printed. bodies[].fit_rms_mm and the table's body line give the level.
TEST(CliBody, FitRmsLevelMatchesWhiteMarkerNoise) {
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_fitrms_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    RigidBodySimulation sim;
    sim.shape_mm = {{-60, -20, 0}, {70, -10, 5}, {10, 55, -8}, {-15, 5, 40}};
    for (NoiseModel& m : sim.rotation) m.h_0 = 2 * 1e-8 / 120;
    sim.marker_noise_mm = 0.01 * double(seed);
    sim.frames = 3000;
    sim.seed = seed;
    const std::string file = (dir / ("b" + std::to_string(seed) + ".c3d")).string();
    WriteC3d(SimulateRigidBody(sim), file);
    const CliRun r = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto body = nlohmann::json::parse(r.out)["bodies"][0];
    // 3n coordinates less 6 pose parameters (docs/method.md §14.1); 18000 degrees of freedom.
    const double expected_mm = sim.marker_noise_mm * std::sqrt((3.0 * 4 - 6) / 4);
    EXPECT_NEAR(body["fit_rms_mm"].get<double>(), expected_mm, 0.03 * expected_mm) << seed;
    const CliRun table = RunCli("analyze " + file + " --body B=M1,M2,M3,M4 --channels B.rx");
    ASSERT_EQ(table.exit_code, 0) << table.err;
    EXPECT_NE(table.out.find("body B: 3000 frames fitted (0 partial), fit_rms "), std::string::npos)
        << table.out;
  }
  fs::remove_all(dir);
}

std::string WriteText(const std::string& name, const std::string& text) {
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_body_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

TEST(CliBody, BadBodiesExitTwoNamingWhatIsWrong) {
  const std::string file = BodyFile("body.c3d", false);
  const std::string line = BodyFile("line.c3d", true);
  auto rejected = [](const std::string& args, const std::string& says) {
    const CliRun r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << "\n" << r.err;
    EXPECT_EQ(r.out, "") << args;
  };
  rejected("analyze " + file + " --body B=M1,M2", "a rigid body needs at least 3 markers (got 2)");
  rejected("analyze " + file + " --body B=M1,M2,M1", "marker 'M1' is listed twice");
  rejected("analyze " + file + " --body B=M1,M2,M9", "'M9'");
  rejected("analyze " + file + " --body B=M1,M2,M9", "body 'B'");
  rejected("analyze " + file + " --body M1,M2,M3", "expected NAME=M1,M2,M3");
  rejected("analyze " + file + " --body B=M1,M2,M3 --body B=M2,M3,M4", "defined twice");
  rejected("analyze " + file + " --body M1=M2,M3,M4", "name of a marker");
  rejected("analyze " + line + " --body L=M1,M2,M3", "collinear markers");
  // The fourth marker off the line makes the body usable again.
  EXPECT_EQ(RunCli("analyze " + line + " --body L=M1,M2,M3,M4 --json").exit_code, 0);
  // D is valid only in frames without A (an outside tester's g_never.csv): said in words, not
  // "found marker D never is" (issue 15).
  std::string never = "t_s";
  for (const char* m : {"A", "B", "C", "D"}) {
    for (const char* axis : {".x [mm]", ".y [mm]", ".z [mm]"}) never += std::string(",") + m + axis;
  }
  never += "\n";
  Rng rng(11);
  for (int k = 0; k < 600; ++k) {
    never += std::to_string(k / 100.0);
    const double at[4][3] = {{0, 0, 0}, {100, 0, 0}, {0, 100, 0}, {0, 0, 100}};
    for (int m = 0; m < 4; ++m) {
      const bool gap = (m == 0 && k % 2 == 1) || (m == 3 && k % 2 == 0);
      for (double c : at[m]) never += "," + (gap ? "" : std::to_string(c + 0.02 * rng.Normal()));
    }
    never += "\n";
  }
  rejected("analyze " + WriteText("never.csv", never) + " --body P=A,B,C,D",
           "marker D is never valid in the same frame as 3 other markers of the body");
}

// A QTM 6DOF TSV export of a static body with white rotation noise about x.
std::string QtmText(const std::string& rot8) {
  std::string s =
      "NO_OF_FRAMES\t2000\nNO_OF_CAMERAS\t4\nNO_OF_BODIES\t1\nFREQUENCY\t100\nNO_OF_ANALOG\t0\n"
      "ANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2020-01-22, 17:47:17\t1.0\n"
      "DATA_INCLUDED\t6D\nBODY_NAMES\tPlate\nFrame\tTime\tPlate X\tY\tZ\tRoll\tPitch\tYaw\t"
      "Residual\tRot[0]\tRot[1]\tRot[2]\tRot[3]\tRot[4]\tRot[5]\tRot[6]\tRot[7]\t" +
      rot8 + "\t\n";
  Rng rng(5);
  char row[400];
  for (int k = 0; k < 2000; ++k) {
    const double a = 2e-4 * rng.Normal();  // rad about x
    const double c = std::cos(a), sn = std::sin(a);
    // Column-major Rx(a): Rot[4] = R11, Rot[5] = R21 = sin a, Rot[7] = R12 = -sin a.
    std::snprintf(
        row, sizeof row,
        "%d\t%.3f\t%.5f\t%.5f\t%.5f\t0\t0\t0\t1.2\t1\t0\t0\t0\t%.9f\t%.9f\t0\t%.9f\t%.9f\t\n",
        k + 1, k / 100.0, 100 + 0.02 * rng.Normal(), -50 + 0.02 * rng.Normal(),
        900 + 0.02 * rng.Normal(), c, sn, -sn, c);
    s += row;
  }
  return s;
}

TEST(CliBody, Qtm6dofExportGivesTheBodyChannelsAndABadLayoutExitsTwo) {
  const std::string good = WriteText("plate_6D.tsv", QtmText("Rot[8]"));
  const CliRun r = RunCli("analyze " + good + " --json --taus m:1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["channels"].size(), 6U);
  EXPECT_EQ(j["channels"][0]["name"], "Plate.rx");
  EXPECT_EQ(j["channels"][0]["unit"], "mrad");
  EXPECT_EQ(j["channels"][5]["name"], "Plate.tz");
  // White noise of 0.2 mrad: the ADEV at tau0 within 5 % (2000 frames: about 2 % scatter).
  const double dev = j["channels"][0]["curves"]["oadev"][0]["dev"];
  EXPECT_NEAR(dev, 0.2, 0.01);
  const std::string bad = WriteText("bad_6D.tsv", QtmText("Rot[9]"));
  const CliRun b = RunCli("analyze " + bad + " --json");
  EXPECT_EQ(b.exit_code, 2) << b.err;
  EXPECT_NE(b.err.find("bad_6D.tsv: line 11, column"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("expected Rot[8]"), std::string::npos) << b.err;
  EXPECT_EQ(b.out, "");
  // noisemap maps markers: a 6DOF export says so (issue 15: it said "found unit ''").
  const CliRun map = RunCli("noisemap " + good);
  EXPECT_EQ(map.exit_code, 2) << map.err;
  EXPECT_NE(map.err.find("a file with no markers"), std::string::npos) << map.err;
  EXPECT_NE(map.err.find("bodies are not mapped"), std::string::npos) << map.err;
  // stream takes markers only, before any connection, and says submit takes the file.
  const CliRun stream = RunCli("stream " + good + " --server 127.0.0.1:1");
  EXPECT_EQ(stream.exit_code, 2) << stream.err;
  EXPECT_NE(stream.err.find("submit takes 6DOF files"), std::string::npos) << stream.err;
}

// `noisemap` on a C3D floor of 9 static markers whose white level grows along x: the JSON
// names the noisiest marker as the worst place, the SVG is written, a bad --at exits 2.
TEST(CliNoiseMap, WorstPlaceInTheJsonAndBadTausExitTwo) {
  Recording rec;
  rec.rate_hz = 100;
  rec.frames = 3000;
  Rng rng(9);
  for (int i = 0; i < 9; ++i) {
    MarkerTrack m;
    m.label = "P" + std::to_string(i);
    const double sigma = 0.01 * (1 + i);  // P8 the noisiest
    const int column = i % 3, row = i / 3;
    for (size_t k = 0; k < rec.frames; ++k) {
      m.x.push_back(-1000 + 1000.0 * column + sigma * rng.Normal());
      m.y.push_back(-1000 + 1000.0 * row + sigma * rng.Normal());
      m.z.push_back(15 + sigma * rng.Normal());
      m.flags.push_back(kSampleValid);
    }
    rec.markers.push_back(std::move(m));
  }
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_body_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string file = (dir / "floor.c3d").string(), svg = (dir / "floor.svg").string();
  WriteC3d(rec, file);
  const CliRun r = RunCli("noisemap " + file + " --at tau0,0.1 --json --plot " + svg);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["schema"], "mocapnoise.noise_map/1");
  ASSERT_EQ(j["places"].size(), 9U);
  ASSERT_EQ(j["adev_spread_mm"].size(), 2U);
  EXPECT_EQ(j["adev_spread_mm"][0]["worst"], "P8");
  EXPECT_EQ(j["adev_spread_mm"][0]["best"], "P0");
  EXPECT_NEAR(j["adev_spread_mm"][0]["max_over_min"].get<double>(), 9, 0.9);
  EXPECT_NE(testing::ReadText(svg).find("worst: P8"), std::string::npos);
  EXPECT_EQ(testing::ReadText(svg).find("not static"), std::string::npos);
  // A marker sliding 50 mm: the figure says the recording is not static (issue 15).
  Recording moving = rec;
  for (size_t k = 0; k < moving.frames; ++k)
    moving.markers[0].x[k] += 50.0 * double(k) / double(moving.frames);
  const std::string moved = (dir / "moved.c3d").string(), moved_svg = (dir / "moved.svg").string();
  WriteC3d(moving, moved);
  const CliRun m = RunCli("noisemap " + moved + " --at tau0 --allow-motion --plot " + moved_svg);
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(testing::ReadText(moved_svg).find("not static: "), std::string::npos);
  EXPECT_NE(testing::ReadText(moved_svg).find("motion, not noise"), std::string::npos);
  // Cameras: named rows without a header keep their first row (an outside tester's find), a
  // header row and blank lines are skipped; each camera is drawn in both views.
  for (const std::string& cams : {std::string("camA,3000,3000,2500\ncamB,-3000,3000,2500\n"
                                              "camC,0,-3000,2400\n"),
                                  std::string("name,x,y,z\ncamA,3000,3000,2500\n\n"
                                              "camB,-3000,3000,2500\ncamC,0,-3000,2400\n"),
                                  std::string("3000,3000,2500\n-3000,3000,2500\n0,-3000,2400\n")}) {
    const std::string cam_file = (dir / "cams.csv").string();
    std::ofstream(cam_file) << cams;
    const CliRun c = RunCli("noisemap " + file + " --at tau0 --json --cameras " + cam_file);
    ASSERT_EQ(c.exit_code, 0) << c.err;
    const auto cj = nlohmann::json::parse(c.out);
    ASSERT_EQ(cj["cameras_mm"].size(), 3U) << cams;
    EXPECT_EQ(cj["cameras_mm"][0][0].get<double>(), 3000) << cams;
  }
  // A non-finite or absurd camera coordinate (beyond 1e5 mm = 100 m) is an error naming the
  // file, line and cell, not a null in the JSON and a plot scaled to it (issue 15).
  for (const auto& [row, cell] :
       {std::pair<std::string, std::string>{"C2,1e9,nan,0", "'1e9' in cell 2 (x)"},
        {"C2,1,nan,0", "'nan' in cell 3 (y)"},
        {"5,6,inf", "'inf' in cell 3 (z)"},
        {"-100001,0,0", "'-100001' in cell 1 (x)"}}) {
    const std::string cam_file = (dir / "cam_bad.csv").string();
    std::ofstream(cam_file) << "C1,100,200,3000\n" << row << "\n";
    const CliRun c = RunCli("noisemap " + file + " --at tau0 --json --cameras " + cam_file);
    EXPECT_EQ(c.exit_code, 2) << row << ": " << c.err;
    EXPECT_NE(c.err.find(cam_file + ": line 2"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find(cell), std::string::npos) << c.err;
    EXPECT_EQ(c.out, "") << row;
  }
  const CliRun bad = RunCli("noisemap " + file + " --at 0.1,-2");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--at"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.out, "");
}

}  // namespace
}  // namespace mocapnoise
