// The mocapnoise binary as scripts use it: JSON contract, text readers, and bad input giving
// exit 2 with a message naming the position and nothing printed as a result.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "mocapnoise/version.h"
#include "support/refdata.h"
#include "support/run_cli.h"

namespace mocapnoise {
namespace {

namespace fs = std::filesystem;

using testing::CliRun;
using testing::RunCli;

fs::path TempFile(const std::string& name, const std::string& content) {
  fs::path dir = fs::temp_directory_path() / ("mocapnoise_in_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  fs::path p = dir / name;
  std::ofstream(p, std::ios::binary) << content;
  return p;
}

const char* kFixture = "tests/data/static_two_markers.c3d";

TEST(Cli, AnalyzeJsonContract) {
  CliRun r = RunCli(std::string("analyze ") + kFixture + " --estimator oadev,mdev --psd --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["schema"], "mocapnoise.analysis/1");
  EXPECT_EQ(j["input"]["format"], "c3d");
  EXPECT_EQ(j["input"]["frames"], 36000);
  EXPECT_EQ(j["input"]["rate_hz"], 120.0);
  ASSERT_EQ(j["channels"].size(), 7u);  // 3 axes x 2 markers + dist
  EXPECT_EQ(j["channels"][6]["name"], "dist(M1,M2)");
  for (const auto& ch : j["channels"]) {
    EXPECT_EQ(ch["unit"], "mm");
    EXPECT_EQ(ch["data_type"], "freq");
    EXPECT_LT(ch["valid"].get<int>(), ch["samples"].get<int>());  // occlusions are gaps
    for (const char* est : {"oadev", "mdev"}) {
      const auto& curve = ch["curves"][est];
      ASSERT_GE(curve.size(), 10u);
      for (const auto& p : curve) {
        for (const char* k : {"m", "tau_s", "dev", "terms", "edf", "alpha", "lo", "hi"}) {
          ASSERT_TRUE(p.contains(k)) << k;
        }
        EXPECT_LE(p["lo"].get<double>(), p["dev"].get<double>());
        EXPECT_GE(p["hi"].get<double>(), p["dev"].get<double>());
      }
    }
    ASSERT_TRUE(ch["psd"].is_object());
  }
  // The fixture's 14.4 Hz line is found on every axis.
  double f = j["channels"][0]["psd"]["peaks"][0]["f_hz"];
  EXPECT_NEAR(f, 14.4, 0.05);
  const auto& pair = j["pair"];
  ASSERT_TRUE(pair.is_object());
  EXPECT_NEAR(pair["mu_e"].get<double>(), 160.5775, 0.01);
  for (const char* k : {"mu1", "sigma1", "mu2", "sigma2", "cov12", "rho12", "mu_L", "sigma_L",
                        "sigma_A1", "sigma_A2", "sigma_B", "sigma_C"}) {
    EXPECT_TRUE(pair.contains(k)) << k;
  }
}

TEST(Cli, SeriesMatchesStable32) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  auto path = root / "frequency-stability" / "phasedat" / "PHASE.DAT";
  CliRun r =
      RunCli("analyze " + path.string() +
             " --format series --data-type phase --tau0 1 --hampel off --json --edf stable32");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["channels"].size(), 1u);
  EXPECT_EQ(j["channels"][0]["name"], "series");
  const auto& p = j["channels"][0]["curves"]["oadev"][0];
  EXPECT_EQ(p["terms"], 999);
  EXPECT_NEAR(p["dev"].get<double>(), 2.9223e-01, 2.9223e-5);
  EXPECT_NEAR(p["lo"].get<double>(), 2.8515e-01, 3e-4);  // Stable32 alpha 0 here too
  // The default EDF (sampled data) is the exact 2(N-2)/3 at m = 1 for white FM, not Stable32's.
  CliRun d = RunCli("analyze " + path.string() +
                    " --format series --data-type phase --tau0 1 --hampel off --json --alpha 0");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const auto q = nlohmann::json::parse(d.out)["channels"][0]["curves"]["oadev"][0];
  EXPECT_NEAR(q["edf"].get<double>(), 2.0 * 999 / 3, 3);
  CliRun bad = RunCli("analyze " + path.string() + " --format series --edf averaged");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--edf must be sampled or stable32"), std::string::npos) << bad.err;
}

TEST(Cli, TableAndCsvOutputs) {
  CliRun t = RunCli(std::string("analyze ") + kFixture + " --channels M1.z --taus m:1,10,100");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("M1.z"), std::string::npos);
  EXPECT_NE(t.out.find("oadev"), std::string::npos);
  CliRun c =
      RunCli(std::string("analyze ") + kFixture + " --channels 'dist(M1,M2)' --taus s:0.1,1 --csv");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(c.out.substr(0, 8), "channel,");
  // dist(M1,M2) holds a comma: quoted per RFC 4180, so every row keeps its 10 fields.
  EXPECT_NE(c.out.find("\"dist(M1,M2)\",oadev,12,"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("\"dist(M1,M2)\",oadev,120,"), std::string::npos) << c.out;
}

// A second plot at the same path with fewer pages removes the first one's further pages (which
// would otherwise look current) and nothing else.
TEST(Cli, PlotRemovesStalePagesOfAnEarlierRun) {
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_plot_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string svg = (dir / "x.svg").string();
  CliRun r = RunCli(std::string("analyze ") + kFixture +
                    " --estimator adev,oadev,mdev,hdev --plot " + svg);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir / "x-2.svg")) << r.err;
  std::ofstream(dir / "x-2.svg.txt") << "notes";
  std::ofstream(dir / "y-3.svg") << "another plot";
  r = RunCli(std::string("analyze ") + kFixture + " --channels M1.x --plot " + svg);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "x.svg"));
  EXPECT_FALSE(fs::exists(dir / "x-2.svg"));
  EXPECT_NE(r.err.find("removed 1 page(s) of an earlier plot"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir / "x-2.svg.txt"));
  EXPECT_TRUE(fs::exists(dir / "y-3.svg"));
  fs::remove_all(dir);
}

TEST(Cli, InspectPointAt) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  CliRun r = RunCli("inspect " + (root / "c3d" / "Eb015si.c3d").string() +
                    " --json --point-at 9:0 --point-at 17:17");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["processor"], "mips");
  EXPECT_EQ(j["storage"], "int16");
  EXPECT_EQ(j["points"], 26);
  EXPECT_EQ(j["analog_channels"], 16);
  EXPECT_NEAR(j["samples"][0]["x"].get<double>(), 250.4167, 1e-4);
  EXPECT_NEAR(j["samples"][1]["z"].get<double>(), 564.4167, 1e-4);
  CliRun mac = RunCli("inspect " + (root / "c3d" / "MACsample.c3d").string() + " --json");
  auto jm = nlohmann::json::parse(mac.out);
  EXPECT_EQ(jm["scale_warnings"].size(), 1u);
}

TEST(Cli, ViconCsvAndTrc) {
  std::string csv =
      "\xEF\xBB\xBFTrajectories\n100\n,,Subj:A,,,Subj:B,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n"
      ",,mm,mm,mm,mm,mm,mm\n";
  std::string trc =
      "PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t40\t2\tmm\nFrame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n";
  for (int f = 1; f <= 40; ++f) {
    double v = 0.01 * ((f * 37) % 11);
    std::string a =
        std::to_string(100 + v) + "," + std::to_string(5 - v) + "," + std::to_string(1 + v);
    std::string b =
        f == 7 ? ",," : std::to_string(v) + "," + std::to_string(v) + "," + std::to_string(v);
    csv += std::to_string(f) + ",0," + a + "," + b + "\n";
    std::string at =
        std::to_string(100 + v) + "\t" + std::to_string(5 - v) + "\t" + std::to_string(1 + v);
    std::string bt =
        f == 7 ? "\t\t" : std::to_string(v) + "\t" + std::to_string(v) + "\t" + std::to_string(v);
    trc +=
        std::to_string(f) + "\t" + std::to_string((f - 1) / 100.0) + "\t" + at + "\t" + bt + "\n";
  }
  csv += "\nDevices\n1000\n";
  for (auto [name, content] : {std::pair{"v.csv", csv}, std::pair{"t.trc", trc}}) {
    CliRun r = RunCli("analyze " + TempFile(name, content).string() + " --hampel off --json");
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["input"]["rate_hz"], 100.0) << name;
    EXPECT_EQ(j["input"]["frames"], 40) << name;
    EXPECT_EQ(j["input"]["markers"], nlohmann::json::array({"A", "B"})) << name;
    EXPECT_EQ(j["channels"][3]["valid"], 39) << name;  // B.x has one occluded frame
  }
  // Plain numeric columns need a rate.
  std::string plain = "t,A.x,A.y,A.z\n";
  for (int i = 0; i < 30; ++i)
    plain += std::to_string(i / 50.0) + "," + std::to_string(i % 3) + ",1,2\n";
  CliRun p = RunCli("analyze " + TempFile("plain.csv", plain).string() + " --hampel off --json");
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_NEAR(nlohmann::json::parse(p.out)["input"]["rate_hz"].get<double>(), 50.0, 1e-9);
}

// ---- bad input: exit 2, a message naming the position, no result on stdout ----

void ExpectRejected(const std::string& args, const std::string& must_contain) {
  CliRun r = RunCli(args);
  EXPECT_EQ(r.exit_code, 2) << args << "\nstderr: " << r.err;
  EXPECT_TRUE(r.out.empty()) << args << " printed: " << r.out.substr(0, 200);
  EXPECT_NE(r.err.find(must_contain), std::string::npos) << args << "\nstderr: " << r.err;
}

std::string FixtureBytes() { return testing::ReadText(kFixture); }

// A time column that does not increase names itself and the last row (it said "plain CSV
// columns carry none" before), for constant, falling and NaN-ended times.
TEST(BadInput, ATimeColumnThatDoesNotIncrease) {
  for (const char* times : {"0,0,0", "2,1,0", "0,1,nan"}) {
    std::string csv = "time,M1.x,M1.y,M1.z\n";
    for (const std::string& t :
         {std::string(1, times[0]), std::string(1, times[2]), std::string(times + 4)}) {
      csv += t + ",1,2,3\n";
    }
    ExpectRejected("inspect " + TempFile("flat_time.csv", csv).string(),
                   "line 4: expected a time column 'time' that increases");
  }
  // Given a rate, the same file is read.
  CliRun r = RunCli("inspect --rate 100 " +
                    TempFile("flat_time.csv", "time,M1.x,M1.y,M1.z\n0,1,2,3\n0,1,2,3\n").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(BadInput, TruncatedC3d) {
  std::string b = FixtureBytes().substr(0, 700);
  ExpectRejected("analyze " + TempFile("trunc.c3d", b).string(), "byte ");
}

TEST(BadInput, TruncatedInsideHeader) {
  ExpectRejected("inspect " + TempFile("tiny.c3d", FixtureBytes().substr(0, 100)).string(),
                 "byte 0: expected a 512-byte C3D header block");
}

TEST(BadInput, WrongProcessorByte) {
  std::string b = FixtureBytes();
  b[512 + 3] = char(99);
  ExpectRejected("analyze " + TempFile("proc.c3d", b).string(),
                 "byte 515: expected processor type");
}

TEST(BadInput, PointerPastTheEnd) {
  std::string b = FixtureBytes();
  b[16] = char(0xff);  // data start block 0x..ff
  b[17] = char(0x7f);
  ExpectRejected("analyze " + TempFile("ptr.c3d", b).string(), "byte 16:");
  std::string p = FixtureBytes().substr(0, 10240);
  p[0] = char(250);  // parameter section far past the end of a 20-block file
  ExpectRejected("analyze " + TempFile("param.c3d", p).string(), "byte 127488");
}

TEST(BadInput, CorruptParameterChain) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  ExpectRejected("analyze " + (root / "c3d" / "bad_parameter_section.c3d").string(), "byte 5773");
}

TEST(BadInput, AllNanChannel) {
  std::string csv = "Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n";
  for (int f = 1; f <= 20; ++f) csv += std::to_string(f) + ",0,,,\n";
  ExpectRejected("analyze " + TempFile("nan.csv", csv).string(), "only gaps");
}

TEST(BadInput, FewerThanThreeSamples) {
  ExpectRejected(
      "analyze " + TempFile("two.txt", "# two values\n1.0\n2.0\n").string() + " --format series",
      "at least 3 valid samples");
}

TEST(BadInput, MalformedCsvRows) {
  std::string head = "Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2,3\n";
  ExpectRejected("analyze " + TempFile("bad1.csv", head + "2,0,1,abc,3\n").string(),
                 "line 7, column 7: expected a number");
  ExpectRejected("analyze " + TempFile("bad2.csv", head + "2,0,1,2\n").string(),
                 "line 7: expected 5 comma-separated fields, found 4");
  ExpectRejected("analyze " + TempFile("bad3.txt", "1\n2\nx\n").string() + " --format series",
                 "line 3, column 1");
}

TEST(BadInput, UsageErrors) {
  ExpectRejected(std::string("analyze ") + kFixture + " --taus bogus", "unknown tau grid");
  ExpectRejected(std::string("analyze ") + kFixture + " --estimator nope", "unknown estimator");
  ExpectRejected(std::string("analyze ") + kFixture + " --channels Q.x", "'Q.x'");
  ExpectRejected(std::string("analyze ") + kFixture + " --confidence 1.5", "confidence");
  // The OS's reason (issue 16 item 9), not a bare "cannot open it".
  ExpectRejected("analyze /nonexistent.c3d",
                 "/nonexistent.c3d: expected a readable file, found open (No such file or "
                 "directory)");
  CliRun help = RunCli("analyze --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--hampel"), std::string::npos);
}

TEST(Cli, VersionIsTheProjectVersion) {
  CliRun v = RunCli("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_EQ(v.out, std::string("mocapnoise ") + kVersion + "\n");
}

}  // namespace
}  // namespace mocapnoise

namespace mocapnoise {
namespace {

// ---- Core II: simulate -> analyze --fit, the fit JSON contract, plots, bad requests ----

// Outside tester, session 35: `simulate --markers 5 --storage int16` failed with "EncodeC3d:
// M5 coordinate -475.814053 does not fit int16 at scale 0.010000". Four markers fit; a fifth
// is a usage error that says what int16 holds and what to do.
TEST(CliSimulate, Int16StorageRefusesMarkersOutsideItsRangeClearly) {
  const fs::path dir = fs::temp_directory_path() / ("mocapnoise_i16_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string four = (dir / "four.c3d").string(), five = (dir / "five.c3d").string();
  CliRun ok = RunCli("simulate --h0 1e-4 --duration 10 --markers 4 --storage int16 -o " + four);
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  CliRun bad = RunCli("simulate --h0 1e-4 --duration 10 --markers 5 --storage int16 -o " + five);
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("327.67 mm"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("marker M5"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("--storage float"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(five)) << "nothing is written";
  fs::remove_all(dir);
}

TEST(CliFit, SimulateAnalyzeFitRoundTrip) {
  fs::path dir = fs::temp_directory_path() / ("mocapnoise_fit_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string c3d = (dir / "sim.c3d").string(), csv = (dir / "sim.csv").string();
  const std::string model =
      "--h0 1.4e-6 --hm2 4.59e-8 --gm 1.58e-2,0.1 --gm 4.72e-3,1.0 --sin 1.75e-3,0.05";
  CliRun s = RunCli("simulate " + model + " --duration 17476 --markers 1 --seed 3 -o " +
                    c3d);  // 2^21 samples
  ASSERT_EQ(s.exit_code, 0) << s.err;
  CliRun s2 = RunCli("simulate " + model + " --duration 60 --markers 2 -o " + csv);
  ASSERT_EQ(s2.exit_code, 0) << s2.err;
  CliRun csvread = RunCli("inspect " + csv + " --json");
  ASSERT_EQ(csvread.exit_code, 0) << csvread.err;
  EXPECT_EQ(nlohmann::json::parse(csvread.out)["frames"], 7200);

  const std::string svg = (dir / "fit.svg").string();
  CliRun a = RunCli("analyze " + c3d + " --channels M1.x --fit auto --json --plot " + svg);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto j = nlohmann::json::parse(a.out);
  const auto& fit = j["channels"][0]["fit"];
  ASSERT_TRUE(fit.is_object());
  for (const char* k :
       {"method",   "weights", "estimator",   "gm",          "sin",          "h_m2",       "h_m1",
        "h_0",      "h_1",     "h_2",         "drift",       "gauss_markov", "sinusoids",  "ci95",
        "deviance", "bic",     "termination", "evaluations", "seconds",      "model_curve"}) {
    EXPECT_TRUE(fit.contains(k)) << k;
  }
  EXPECT_EQ(fit["method"], "varpro");
  EXPECT_EQ(fit["weights"], "gls");            // the default since issue 10
  ASSERT_TRUE(fit["components"].is_object());  // the component curves, as before issue 10
  EXPECT_TRUE(fit["components"]["dev"].is_object());
  ASSERT_TRUE(fit["terms"].is_array());
  for (const auto& c : fit["terms"]) {
    EXPECT_TRUE(c.contains("kind") && c.contains("detectability") && c.contains("parameters"));
    for (const auto& p : c["parameters"]) EXPECT_EQ(p["ci95"].size(), 2u) << c["name"];
  }
  // The table reads each detectability as the README does: below 2 not seen, 2-5 marginal.
  CliRun t = RunCli("analyze " + c3d + " --channels M1.x,M1.y,M1.z --fit auto");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  std::istringstream lines(t.out);
  int labelled = 0;
  for (std::string line; std::getline(lines, line);) {
    const size_t at = line.find("detectability ");
    if (at == std::string::npos) continue;
    const double d = std::stod(line.substr(at + 14));
    const bool not_seen = line.find("(not seen)") != std::string::npos;
    const bool marginal = line.find("(marginal)") != std::string::npos;
    EXPECT_EQ(not_seen, d < 2) << line;
    EXPECT_EQ(marginal, d >= 2 && d < 5) << line;
    ++labelled;
  }
  EXPECT_GT(labelled, 0) << t.out;
  // GLS weights: the p-value comes from the whitened GLS objective (docs/method.md §10), and
  // structures_tried keeps bic (deviance + p ln n) beside the score the selection ranked by.
  EXPECT_EQ(fit["goodness_of_fit"]["statistic"], "gls_objective");
  EXPECT_GT(fit["goodness_of_fit"]["value"].get<double>(), 0.0);
  for (const auto& c : fit["structures_tried"]) {
    EXPECT_TRUE(c["bic"].is_number() && c["score"].is_number()) << c.dump();
  }
  EXPECT_EQ(fit["termination"], "converged");
  EXPECT_EQ(fit["gm"], 2);
  EXPECT_EQ(fit["sin"], 1);
  EXPECT_NEAR(fit["h_0"].get<double>() / 1.4e-6, 1.0, 0.05);
  EXPECT_NEAR(fit["gauss_markov"][0]["tc_s"].get<double>(), 0.1, 0.03);
  EXPECT_EQ(fit["ci95"]["gauss_markov"].size(), 2u);
  EXPECT_EQ(fit["ci95"]["h_0"].size(), 2u);
  EXPECT_GE(fit["model_curve"].size(), 40u);
  std::string plot = testing::ReadText(svg);
  EXPECT_NE(plot.find("<svg"), std::string::npos);
  EXPECT_NE(plot.find("fitted total"), std::string::npos);
  EXPECT_NE(plot.find("Gauss–Markov T_c = "), std::string::npos);  // not gauss_markov_1
  EXPECT_NE(plot.find("τ (s)"), std::string::npos);

  // The fit output feeds simulate --model.
  const std::string fitted = (dir / "fit.json").string();
  std::ofstream(fitted) << a.out;
  CliRun again =
      RunCli("simulate --model " + fitted + " --duration 30 -o " + (dir / "again.c3d").string());
  EXPECT_EQ(again.exit_code, 0) << again.err;

  // Forced structure and the other solvers run and say how they ended.
  CliRun forced = RunCli("analyze " + c3d + " --channels M1.x --fit sa-aco --gm 2 --sin 1 --json");
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_EQ(nlohmann::json::parse(forced.out)["channels"][0]["fit"]["method"], "sa-aco");
  CliRun lm = RunCli("analyze " + c3d + " --channels M1.x --fit lm --gm 1 --sin 0 --weights ols");
  ASSERT_EQ(lm.exit_code, 0) << lm.err;
  EXPECT_NE(lm.out.find("fit (lm, ols)"), std::string::npos);
}

TEST(CliFit, BadRequestsExitTwo) {
  fs::path dir = fs::temp_directory_path() / ("mocapnoise_fitbad_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string out = (dir / "x.c3d").string();
  ExpectRejected("simulate --h0 -1 -o " + out, "h_0 must be finite and >= 0");
  ExpectRejected("simulate --h0 nan -o " + out, "h_0");
  ExpectRejected("simulate --h0 1e-6 --gm 0.01,-2 -o " + out, "tc_s must be positive");
  ExpectRejected("simulate --h0 1e-6 --sin 0.001,100 --rate 120 -o " + out, "above the Nyquist");
  ExpectRejected("simulate --h0 1e-6 --duration 0 -o " + out, "duration");
  ExpectRejected("simulate --h0 1e-6 -o " + (dir / "x.txt").string(), ".csv or .c3d");
  ExpectRejected(std::string("analyze ") + kFixture + " --fit auto --gm 5", "--gm must be 0..4");
  // A bad --model file is the user's to fix (2), not an internal error (1).
  ExpectRejected(
      "simulate --model " + TempFile("m.json", R"({"h_0": "x"})").string() + " -o " + out,
      "h_0 must be a number, got \"x\"");
  ExpectRejected(
      "simulate --model " + TempFile("m2.json", R"({"colour": 1})").string() + " -o " + out,
      "unknown model field 'colour'");
  ExpectRejected(std::string("analyze ") + kFixture + " --fit bogus", "--fit must be");
  ExpectRejected(std::string("analyze ") + kFixture + " --gm 2", "need --fit");
  ExpectRejected(std::string("analyze ") + kFixture + " --fit auto --data-type phase",
                 "frequency-type");
  ExpectRejected(std::string("analyze ") + kFixture + " --channels M1.x --fit auto --sin 2 --gm 0",
                 "sinusoid frequency seed");
  std::string shortseries;
  for (int i = 0; i < 100; ++i) shortseries += std::to_string(i % 7) + "\n";
  // Too short to fit is the channel's outcome, not the run's (issue 16): curves, no fit.
  CliRun short_fit = RunCli("analyze " + TempFile("short.txt", shortseries).string() +
                            " --format series --fit auto --json");
  ASSERT_EQ(short_fit.exit_code, 0) << short_fit.err;
  const auto shortj = nlohmann::json::parse(short_fit.out);
  EXPECT_EQ(shortj["channels"][0]["status"], "too_short_to_fit");
  EXPECT_NE(shortj["channels"][0]["reason"].get<std::string>().find("256 valid samples"),
            std::string::npos);
  EXPECT_TRUE(shortj["channels"][0]["fit"].is_null());
}

// Issue 16 item 6: a plain summary per channel, the coefficients in physical form (derived in
// docs/method.md §9), the fit and the PSD as CSV sections, and the spectrum in the PSD JSON.
TEST(CliOutputs, SummaryPhysicalFormCsvSectionsAndSpectrum) {
  fs::path dir = fs::temp_directory_path() / ("mocapnoise_out_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string c3d = (dir / "white.c3d").string();
  // White noise of h0 = 6.7e-6 mm^2 s at 120 Hz: sqrt(h0 * 60) = 0.02005 mm RMS per frame;
  // with the random walk the OADEV has its minimum near 7 s.
  ASSERT_EQ(RunCli("simulate --h0 6.7e-6 --hm2 1e-8 --duration 1200 --rate 120 --markers 1 "
                   "--seed 11 -o " +
                   c3d)
                .exit_code,
            0);
  const std::string args = "analyze " + c3d + " --channels M1.z --fit auto --bootstrap 0 --psd";
  CliRun j = RunCli(args + " --json");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const auto ch = nlohmann::json::parse(j.out)["channels"][0];
  const auto& fit = ch["fit"];
  const auto& phys = fit["physical"];
  const double tau0 = 1.0 / 120;
  EXPECT_NEAR(phys["white_rms_per_frame"].get<double>(), 0.02005, 0.02005 * 0.05);
  EXPECT_DOUBLE_EQ(phys["white_rms_per_frame"].get<double>(),
                   std::sqrt(fit["h_0"].get<double>() / (2 * tau0)));
  EXPECT_DOUBLE_EQ(phys["random_walk_k"].get<double>(),
                   std::numbers::pi * std::sqrt(2 * fit["h_m2"].get<double>()));
  ASSERT_EQ(phys["gauss_markov"].size(), fit["gauss_markov"].size());
  for (size_t k = 0; k < fit["gauss_markov"].size(); ++k) {
    const auto& g = fit["gauss_markov"][k];
    EXPECT_DOUBLE_EQ(phys["gauss_markov"][k]["sigma"].get<double>(),
                     g["qc"].get<double>() * std::sqrt(g["tc_s"].get<double>() / 2));
  }
  // The spectrum: decimated to at most 257 points, increasing in f, and on the white floor
  // (the Welch density of white noise equals h0, docs/method.md §7) at high frequencies.
  const auto& f = ch["psd"]["spectrum"]["f_hz"];
  const auto& d = ch["psd"]["spectrum"]["density"];
  ASSERT_EQ(f.size(), d.size());
  EXPECT_GT(f.size(), 50u);
  EXPECT_LE(f.size(), 257u);
  for (size_t i = 1; i < f.size(); ++i) EXPECT_GT(f[i].get<double>(), f[i - 1].get<double>());
  EXPECT_NEAR(d[d.size() - 10].get<double>(), 6.7e-6, 6.7e-6 * 0.2);
  // The last band's mean frequency lies just below the Nyquist frequency.
  EXPECT_GT(f[f.size() - 1].get<double>(), 55);
  EXPECT_LE(f[f.size() - 1].get<double>(), 60);

  CliRun t = RunCli(args);
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("  white noise 0.02"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find(" mm RMS per frame at 120 Hz"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("best averaging time "), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("physical: white "), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("h_0  (white)       = "), std::string::npos) << t.out;

  CliRun c = RunCli(args + " --csv");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(c.out.rfind("channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit\n", 0), 0u);
  EXPECT_NE(c.out.find("\n\n# fit\nchannel,parameter,value,unit,ci95_lo,ci95_hi\n"),
            std::string::npos);
  EXPECT_NE(c.out.find("\nM1.z,h_0,"), std::string::npos);
  EXPECT_NE(c.out.find(",mm^2 s,"), std::string::npos);
  EXPECT_NE(c.out.find("\nM1.z,white_rms_per_frame,0.02"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("\nM1.z,white_detectability,"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("\nM1.z,goodness_of_fit_p,"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("\nM1.z,goodness_of_fit_gls_objective,"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("\n\n# psd\nchannel,kind,f_hz,value,unit\n"), std::string::npos);
  EXPECT_NE(c.out.find(",mm^2/Hz\n"), std::string::npos);
  fs::remove_all(dir);
}

// Outside tester, issue 15: the PSD line in the table ("amplitude 3.0063e-01") had no unit.
TEST(CliOutputs, PsdLinesCarryTheirUnit) {
  const fs::path dir = fs::temp_directory_path() / ("mocapnoise_psd_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (const int seed : {3, 4, 5}) {
    const std::string c3d = (dir / ("sin" + std::to_string(seed) + ".c3d")).string();
    ASSERT_EQ(RunCli("simulate --h0 6.7e-6 --sin 0.3,2.5 --duration 300 --rate 120 --markers 1 "
                     "--seed " +
                     std::to_string(seed) + " -o " + c3d)
                  .exit_code,
              0);
    const CliRun t = RunCli("analyze " + c3d + " --channels M1.z --psd");
    ASSERT_EQ(t.exit_code, 0) << t.err;
    EXPECT_NE(t.out.find(" Hz  amplitude "), std::string::npos) << t.out;
    EXPECT_NE(t.out.find(" mm peak  x"), std::string::npos) << t.out;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mocapnoise
