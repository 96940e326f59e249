// Studies (issue 12): the more-is-worse test's statistics, the checks of BuildStudy, and the
// acceptance rates on families simulated from the paper's Table A1 b) (T40, y1) rows for 3..10
// cameras: a planted fault (white level h_0 x 1.3 at one step; separately an added
// Gauss-Markov term) found at that step and channel, and no anomaly without a fault, each in
// >= 95 % of 20 seeds. Members are 2^15 samples (273 s at 120 Hz) so ctest stays fast;
// MOCAPNOISE_STUDY_SAMPLES=1048576 runs the same rates on 2^20-sample members (README
// "Comparing camera setups").

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>

#include "mocapnoise/error.h"
#include "mocapnoise/report/model_json.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/study.h"

namespace mocapnoise {
namespace {

TEST(StudyStatistics, DigammaTrigammaAndNormalQuantile) {
  EXPECT_NEAR(Digamma(1), -0.57721566490153286, 1e-12);
  EXPECT_NEAR(Digamma(0.5), -1.9635100260214235, 1e-12);
  EXPECT_NEAR(Trigamma(1), std::numbers::pi * std::numbers::pi / 6, 1e-12);
  EXPECT_NEAR(Trigamma(0.5), std::numbers::pi * std::numbers::pi / 2, 1e-11);
  EXPECT_NEAR(NormalUpperQuantile(0.025), 1.959963984540054, 1e-9);
  EXPECT_NEAR(NormalUpperQuantile(1e-6), 4.753424308822899, 1e-8);
}

StudyMember Member(const std::string& name, const std::string& cameras, double dev) {
  StudyMember m;
  m.name = name;
  m.labels = {{"cameras", cameras}};
  m.rate_hz = 120;
  StudyChannel c{"M1.x", "mm", {}, std::nullopt};
  for (int64_t k = 1; k <= 64; k *= 2) {
    DeviationPoint p;
    p.m = k;
    p.tau_s = double(k) / 120;
    p.dev = dev / std::sqrt(double(k));
    p.terms = 10000 / k;
    p.edf = 5000.0 / double(k);
    c.curve.push_back(p);
  }
  m.channels.push_back(c);
  return m;
}

StudyOptions ByCameras() {
  StudyOptions o;
  o.by = "cameras";
  return o;
}

TEST(Study, OrdersByTheNumberAndFindsTheStepThatGrew) {
  // Given out of order; 5 cameras are 30 % noisier than 4 at every tau.
  Study s =
      BuildStudy({Member("c5", "5", 1.3), Member("c2", "2", 2), Member("c4", "4", 1)}, ByCameras());
  ASSERT_EQ(s.members.size(), 3u);
  EXPECT_EQ(s.members[0].name, "c2");
  EXPECT_EQ(s.values, (std::vector<double>{2, 4, 5}));
  EXPECT_EQ(s.order, (std::vector<size_t>{1, 2, 0}));
  ASSERT_EQ(s.anomalies.size(), 1u);
  EXPECT_EQ(s.members[s.anomalies[0].from].name, "c4");
  EXPECT_EQ(s.members[s.anomalies[0].to].name, "c5");
  EXPECT_NEAR(s.anomalies[0].ratio, 1.3, 1e-12);
  EXPECT_EQ(s.test.tests, 14);  // 2 steps x 7 octaves
  // Below the minimum ratio: not reported, however significant.
  StudyOptions o = ByCameras();
  o.min_ratio = 1.4;
  EXPECT_TRUE(BuildStudy({Member("c5", "5", 1.3), Member("c4", "4", 1)}, o).anomalies.empty());
}

TEST(Study, BadMembersAreErrorsThatNameThem) {
  auto message = [](std::vector<StudyMember> m, const StudyOptions& o = ByCameras()) {
    try {
      BuildStudy(std::move(m), o);
    } catch (const SpecError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  StudyMember fast = Member("fast", "3", 1);
  fast.rate_hz = 100;
  EXPECT_NE(message({Member("a", "2", 1), fast}).find("sample rates"), std::string::npos);
  EXPECT_NE(message({Member("a", "2", 1), Member("b", "many", 1)}).find("'many' is not a number"),
            std::string::npos);
  // strtod reads hexadecimal; a label is decimal or not a number.
  EXPECT_NE(message({Member("a", "2", 1), Member("b", "0x10", 1)}).find("'0x10' is not a number"),
            std::string::npos);
  // A first member without the compared estimator's curve: the hint is --estimator.
  StudyMember no_oadev = Member("m", "2", 1);
  no_oadev.channels.clear();
  no_oadev.failed_channels["M1.x"] = "no oadev curve";
  EXPECT_NE(message({no_oadev, Member("b", "3", 1)}).find("compare an --estimator"),
            std::string::npos);
  StudyOptions other = ByCameras();
  other.by = "room";
  EXPECT_NE(message({Member("a", "2", 1), Member("b", "3", 1)}, other).find("no label 'room'"),
            std::string::npos);
  EXPECT_NE(message({Member("a", "2", 1), Member("b", "2", 1)}).find("both have cameras=2"),
            std::string::npos);
  StudyMember dead = Member("dead", "3", 1);
  dead.channels.clear();
  dead.failed_channels["M1.x"] = "no valid samples";
  EXPECT_NE(message({Member("a", "2", 1), dead})
                .find("dead has no curve for channel M1.x (no "
                      "valid samples)"),
            std::string::npos);
  StudyMember cm = Member("cm", "3", 1);
  cm.channels[0].unit = "cm";
  EXPECT_NE(message({Member("a", "2", 1), cm}).find("in 'cm' in cm"), std::string::npos);
  // Categorical: ordered by text, no test.
  StudyOptions cat = ByCameras();
  cat.numeric = false;
  Study s = BuildStudy({Member("b", "vantage", 2), Member("a", "bonita", 1)}, cat);
  EXPECT_EQ(s.members[0].name, "a");
  EXPECT_TRUE(s.anomalies.empty());
  EXPECT_EQ(s.test.tests, 0);
}

TEST(Study, RanksMembersAndFindsDropsAndOutliers) {
  auto study = [](std::vector<double> devs) {
    std::vector<StudyMember> ms;
    for (size_t k = 0; k < devs.size(); ++k) {
      ms.push_back(Member("c" + std::to_string(k + 2), std::to_string(k + 2), devs[k]));
    }
    return BuildStudy(ms, ByCameras());
  };
  const Study flat = study({1, 1, 1, 1, 1});
  EXPECT_TRUE(flat.extremes.empty());
  EXPECT_GT(flat.extremes_test.tests, 0);
  const Study drop = study({1, 1, 0.6, 1, 1});
  ASSERT_EQ(drop.extremes.size(), 1u);
  EXPECT_EQ(drop.extremes[0].kind, Extremum::Kind::kDrop);
  EXPECT_EQ(drop.members[drop.extremes[0].member].name, "c4");
  EXPECT_NEAR(drop.extremes[0].ratio_prev, 0.6, 1e-12);
  // The best member at every nominal tau the curves reach (tau0 and 1/120 * 2^k up to 64/120 s:
  // only tau0 here), and none at 1 s or 10 s.
  ASSERT_EQ(drop.ranking.size(), 1u);
  EXPECT_EQ(drop.members[drop.ranking[0].member].name, "c4");
  EXPECT_NEAR(drop.ranking[0].dev, 0.6, 1e-12);
  const Study peak = study({1, 1, 1.6, 1, 1});
  ASSERT_EQ(peak.extremes.size(), 1u);
  EXPECT_EQ(peak.extremes[0].kind, Extremum::Kind::kOutlier);
  EXPECT_EQ(peak.members[peak.extremes[0].member].name, "c4");
  // A member between a lower and a higher one is neither: the family's trend.
  EXPECT_TRUE(study({1.6, 1.3, 1, 0.8, 0.6}).extremes.empty());
  // Below min_ratio (x1.05 against 1.1) nothing is reported, however precise the curves.
  EXPECT_TRUE(study({1, 1, 0.95, 1, 1}).extremes.empty());
}

// ---- acceptance rates on simulated families ----

// The rows of tests/data/study/t40_y1.json for 3..10 cameras, with the fits' numerical zeros
// (h_-1 ~ 1e-19, h_2 ~ 1e-69, q_c3 ~ 1e-11) dropped: they change no curve and cost time.
std::vector<std::pair<int, NoiseModel>> T40Rows() {
  std::ifstream in("tests/data/study/t40_y1.json");
  nlohmann::json j;
  in >> j;
  std::vector<std::pair<int, NoiseModel>> rows;
  for (nlohmann::json m : j) {
    const int cameras = m["labels"]["cameras"];
    if (cameras < 3) continue;  // 2 cameras: a different noise shape (see the README)
    m.erase("name");
    m.erase("labels");
    NoiseModel model = report::ModelFromJson(m);
    if (model.h_m1 < 1e-15) model.h_m1 = 0;
    if (model.h_2 < 1e-20) model.h_2 = 0;
    std::erase_if(model.gauss_markov, [](const GaussMarkovTerm& g) { return g.qc < 1e-8; });
    rows.emplace_back(cameras, model);
  }
  return rows;
}

int64_t Samples() {
  const char* env = std::getenv("MOCAPNOISE_STUDY_SAMPLES");
  return env ? std::atoll(env) : int64_t{1} << 15;
}

constexpr int kFaultyCameras = 5;  // the step 4 -> 5 cameras

// A member: two independent channels "x" and "y" of `model` (columns of a recording, so the
// test simulates only what it compares).
StudyMember SimulatedMember(const NoiseModel& model, int cameras, uint64_t seed) {
  Recording rec;
  rec.path = "simulated";
  rec.format = RecordingFormat::kSimulated;
  rec.rate_hz = 120;
  rec.frames = size_t(Samples());
  for (uint64_t axis = 0; axis < 2; ++axis) {
    rec.columns.push_back({axis == 0 ? "x" : "y",
                           SimulateSeries(model, Samples(), 1 / rec.rate_hz,
                                          seed * 100000 + uint64_t(cameras) * 10 + axis),
                           "mm", 0});
  }
  AnalysisSpec spec;
  spec.threads = 2;
  ProgressSink sink;
  return StudyMemberFromAnalysis("cam" + std::to_string(cameras),
                                 {{"cameras", std::to_string(cameras)}}, Analyze(rec, spec, sink),
                                 Estimator::kOadev);
}

// Found: an anomaly at 4 -> 5 cameras on channel x, and none at another step.
bool FoundAtTheStep(const Study& s) {
  bool at_step = false;
  for (const MoreIsWorse& a : s.anomalies) {
    if (s.values[a.to] != kFaultyCameras) return false;
    at_step = at_step || a.channel == "x";
  }
  return at_step;
}

std::string Describe(const Study& s) {
  std::string d;
  for (const MoreIsWorse& a : s.anomalies) {
    d += " " + a.channel + " " + s.members[a.from].name + "->" + s.members[a.to].name + " x" +
         std::to_string(a.ratio) + " at " + std::to_string(a.tau_s) + " s z " +
         std::to_string(a.z) + ";";
  }
  return d;
}

// The three families of each seed share the members without a fault. Prints the rates
// ("[study rates] ...") and the anomalies of every seed that missed.
TEST(StudyRates, FaultsFoundAtTheirStepAndNoAnomalyWithoutOne) {
  constexpr int kSeeds = 20;
  const auto rows = T40Rows();
  int clean = 0, white = 0, gm = 0, no_extreme = 0, drop = 0;
  std::string misses;
  for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
    std::vector<StudyMember> members;
    NoiseModel faulty;
    for (const auto& [cameras, model] : rows) {
      members.push_back(SimulatedMember(model, cameras, seed));
      if (cameras == kFaultyCameras) faulty = model;
    }
    const Study none = BuildStudy(members, ByCameras());
    clean += none.anomalies.empty();
    no_extreme += none.extremes.empty();
    if (!none.extremes.empty()) {
      misses += "\n  extreme without a fault, seed " + std::to_string(seed) + ": " +
                none.members[none.extremes[0].member].name + " at " +
                std::to_string(none.extremes[0].tau_s) + " s";
    }
    if (!none.anomalies.empty())
      misses += "\n  no fault, seed " + std::to_string(seed) + ":" + Describe(none);
    auto with = [&](const NoiseModel& m) {
      std::vector<StudyMember> f = members;
      for (StudyMember& x : f) {
        if (x.labels["cameras"] == std::to_string(kFaultyCameras))
          x = SimulatedMember(m, kFaultyCameras, seed);
      }
      return BuildStudy(std::move(f), ByCameras());
    };
    NoiseModel w = faulty;
    w.h_0 *= 1.3;  // the white level of the 5-camera reconstruction x 1.3
    const Study sw = with(w);
    white += FoundAtTheStep(sw);
    if (!FoundAtTheStep(sw))
      misses += "\n  white, seed " + std::to_string(seed) + ":" + Describe(sw);
    NoiseModel g = faulty;
    g.gauss_markov.push_back({2.0e-2, 0.3});  // a correlated 0.3 s wobble (sigma 7.7 um)
    NoiseModel d = faulty;
    d.h_0 *= 0.5;  // a notably better 5-camera reconstruction: a drop
    const Study sd = with(d);
    const bool dropped =
        std::any_of(sd.extremes.begin(), sd.extremes.end(), [&](const Extremum& e) {
          return e.kind == Extremum::Kind::kDrop && sd.values[e.member] == kFaultyCameras;
        });
    drop += dropped;
    if (!dropped) misses += "\n  drop missed, seed " + std::to_string(seed);
    const Study sg = with(g);
    gm += FoundAtTheStep(sg);
    if (!FoundAtTheStep(sg)) misses += "\n  GM, seed " + std::to_string(seed) + ":" + Describe(sg);
  }
  std::cout << "[study rates] " << Samples() << " samples a member, " << kSeeds
            << " seeds: no anomaly without a fault " << clean << "/" << kSeeds
            << "; h_0 x 1.3 at 5 cameras found at 4->5 " << white << "/" << kSeeds
            << "; added GM (q_c 2e-2, T_c 0.3 s) found at 4->5 " << gm << "/" << kSeeds
            << "; no drop or outlier without a fault " << no_extreme << "/" << kSeeds
            << "; h_0 x 0.5 at 5 cameras found as a drop " << drop << "/" << kSeeds << misses
            << "\n";
  EXPECT_GE(clean, 19);
  EXPECT_GE(white, 19);
  EXPECT_GE(gm, 19);
  EXPECT_GE(no_extreme, 19);
  EXPECT_GE(drop, 19);
}

}  // namespace
}  // namespace mocapnoise
