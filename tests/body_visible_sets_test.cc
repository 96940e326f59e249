// A body fitted on fewer markers in some frames (issue 15, outside tester): where the markers
// left are thin about an axis, those frames' orientation is far noisier. bodies[].visible_sets
// measures and predicts how much, a warning says when it raises the white orientation noise,
// and --body-min-markers makes such frames gaps so that the curves describe the full set again
// (docs/method.md §14.4).

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/body.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/simulate_body.h"

namespace mocapnoise {
namespace {

constexpr double kMarkerNoiseMm = 0.05;

// B1, B2, B3 nearly in a line along x (3 mm off it), B4 60 mm off it: with B4 missing, the
// rotation about x is set by 3 mm of width instead of ~60.
const std::vector<std::array<double, 3>> kThinShape = {
    {-50, -15, 0}, {50, -15, 0}, {0, -12, 1}, {0, 45, 8}};

RigidBodySimulation ThinBody(uint64_t seed, double rotation_white_rad) {
  RigidBodySimulation sim;
  sim.shape_mm = kThinShape;
  sim.label_prefix = "B";
  for (NoiseModel& m : sim.rotation) m.h_0 = 2 * rotation_white_rad * rotation_white_rad / 120;
  sim.marker_noise_mm = kMarkerNoiseMm;
  sim.frames = 14400;  // 2 min at 120 Hz
  sim.seed = seed;
  return sim;
}

// Marker B4 hidden in runs of 1-60 frames until 10 % of the frames (as an occlusion behind a
// limb would); `hidden[k]` says which.
Recording OccludeFourth(const Recording& full, uint64_t seed, std::vector<bool>* hidden) {
  Recording rec = full;
  Rng rng(500 + seed);
  hidden->assign(rec.frames, false);
  size_t count = 0;
  while (double(count) < 0.10 * double(rec.frames)) {
    const auto start = size_t(rng.Uniform() * double(rec.frames));
    const auto length = 1 + size_t(rng.Uniform() * 60);
    for (size_t k = start; k < std::min(rec.frames, start + length); ++k) {
      count += (*hidden)[k] ? 0 : 1;
      (*hidden)[k] = true;
    }
  }
  MarkerTrack& m = rec.markers[3];
  for (size_t k = 0; k < rec.frames; ++k) {
    if (!(*hidden)[k]) continue;
    m.x[k] = m.y[k] = m.z[k] = NAN;
    m.flags[k] = 0;
  }
  return rec;
}

BodyDefinition Body(size_t min_markers = 3) {
  BodyDefinition b{"B", {"B1", "B2", "B3", "B4"}};
  b.min_markers = min_markers;
  return b;
}

// Variance of one rotation channel over the frames with (partial) or without B4.
double Variance(const std::vector<double>& v, const std::vector<bool>& hidden, bool partial) {
  double sum = 0, sum_sq = 0;
  int64_t n = 0;
  for (size_t k = 0; k < v.size(); ++k) {
    if (hidden[k] != partial || std::isnan(v[k])) continue;
    sum += v[k];
    sum_sq += v[k] * v[k];
    ++n;
  }
  const double mean = sum / double(n);
  return sum_sq / double(n) - mean * mean;
}

// The fit_rms level warning (FitRmsLevelWarning): 3 of 4 markers give sqrt(1 / 1.5) = 0.82
// times the level of all four.
void ExpectFitRmsLevelWarning(const std::string& w, const char* ratio) {
  for (const char* part : {"B.fit_rms: ", "(10.", "fewer of its 4 markers", ratio,
                           "steps with the visibility", "--body-min-markers 4"}) {
    EXPECT_NE(w.find(part), std::string::npos) << part << " in " << w;
  }
}

// With marker noise only, the gain of the 3-marker set is the ratio of the orientation
// channels' spread in those frames to that in the full frames (a level, not the steps the code
// measures), and least squares predicts it from the shape: both figures match it per axis.
TEST(VisibleSets, GainOfAThinSubsetMatchesTheChannelsAndTheShape) {
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Recording full = SimulateRigidBody(ThinBody(seed, 0));
    std::vector<bool> hidden;
    const Recording rec = OccludeFourth(full, seed, &hidden);
    const BodyMotion b = FitRigidBody(rec, Body());
    ASSERT_EQ(b.visible_sets.size(), 2U);
    EXPECT_EQ(b.visible_sets[0].markers, (std::vector<std::string>{"B1", "B2", "B3", "B4"}));
    const VisibleSet& three = b.visible_sets[1];
    EXPECT_EQ(three.markers, (std::vector<std::string>{"B1", "B2", "B3"}));
    EXPECT_EQ(three.frames, int64_t(std::count(hidden.begin(), hidden.end(), true)));
    EXPECT_EQ(b.visible_sets[0].frames + three.frames, int64_t(rec.frames));
    const std::vector<double>* series[] = {&b.rx_rad, &b.ry_rad, &b.rz_rad,
                                           &b.tx_mm,  &b.ty_mm,  &b.tz_mm};
    for (size_t c = 0; c < 6; ++c) {
      const double level =
          std::sqrt(Variance(*series[c], hidden, true) / Variance(*series[c], hidden, false));
      const double measured = c < 3 ? three.measured_gain[c] : three.origin_measured_gain[c - 3];
      const double predicted = c < 3 ? three.predicted_gain[c] : three.origin_predicted_gain[c - 3];
      EXPECT_NEAR(measured / level, 1, 0.08) << "seed " << seed << " channel " << c;
      EXPECT_NEAR(predicted / level, 1, 0.08) << "seed " << seed << " channel " << c;
    }
    EXPECT_GT(three.measured_gain[0], 10);  // about the line of B1, B2, B3
    // The origin (all four markers' centroid) is 15 mm off the three's: the rotation's lever.
    EXPECT_GT(three.origin_measured_gain[2], 5);
    ASSERT_EQ(b.warnings.size(), 2U);
    const std::string& w = b.warnings[0];
    for (const char* part :
         {"B: ", "(10.", "fewer than its 4 markers", "with only B1,B2,B3", "orientation about x",
          "(measured)", "B.rx's white noise", "--body-min-markers 4"}) {
      EXPECT_NE(w.find(part), std::string::npos) << part << " in " << w;
    }
    ExpectFitRmsLevelWarning(b.warnings[1], "0.82 times with 3");
  }
}

// --body-min-markers 4: the frames without B4 are gaps (exactly those), and the ADEV at tau0
// is back inside the 95 % bounds of the same recording never occluded, where fitting those
// frames on three markers leaves it far above them.
TEST(VisibleSets, MinMarkersMakesThinFramesGapsAndRestoresTheGapFreeAdev) {
  int inside_gapped = 0, inside_fitted = 0, cases = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Recording full = SimulateRigidBody(ThinBody(seed, 0));
    std::vector<bool> hidden;
    const Recording rec = OccludeFourth(full, seed, &hidden);
    AnalysisSpec spec;
    spec.channels = {"B.rx", "B.ry", "B.rz"};
    spec.curve.confidence = 0.95;
    spec.threads = 1;
    spec.hampel.enabled = false;  // the thin frames' noise is the point, not outliers
    ProgressSink sink;
    spec.bodies = {Body()};
    const AnalysisResult free = Analyze(full, spec, sink);
    const AnalysisResult fitted = Analyze(rec, spec, sink);
    spec.bodies = {Body(4)};
    const AnalysisResult gapped = Analyze(rec, spec, sink);
    ASSERT_EQ(gapped.bodies.at(0).below_min_frames,
              int64_t(std::count(hidden.begin(), hidden.end(), true)));
    EXPECT_TRUE(
        gapped.warnings.empty() ||
        std::none_of(gapped.warnings.begin(), gapped.warnings.end(),
                     [](const std::string& w) { return w.find("fewer than its") != w.npos; }));
    for (size_t c = 0; c < 3; ++c) {
      EXPECT_EQ(gapped.channels[c].valid,
                int64_t(rec.frames) - gapped.bodies.at(0).below_min_frames);
      const DeviationPoint& want = free.channels[c].curves.at(0).second.at(0);
      const double got = gapped.channels[c].curves.at(0).second.at(0).dev;
      const double three = fitted.channels[c].curves.at(0).second.at(0).dev;
      ++cases;
      inside_gapped += got >= want.lo && got <= want.hi;
      if (c == 0) inside_fitted += three >= want.lo && three <= want.hi;
    }
  }
  std::printf(
      "min markers 4: %d/%d tau0 ADEV inside the gap-free 95%% bounds; fitted on 3: %d/20 (rx)\n",
      inside_gapped, cases, inside_fitted);
  EXPECT_GE(inside_gapped, int(0.9 * cases));
  EXPECT_EQ(inside_fitted, 0);
}

// Where the body's own orientation noise dominates (2 mrad against the marker noise's 0.2
// mrad about x with three markers, and 0.05 mm of the origin's own against 0.003 mm), losing B4
// changes nothing measurable: the measured gains are about 1, though the shape predicts 20, and
// nothing warns.
TEST(VisibleSets, DominantBodyNoiseMeasuresNoGainAndDoesNotWarn) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    RigidBodySimulation sim = ThinBody(seed, 2e-3);
    for (NoiseModel& m : sim.translation) m.h_0 = 2 * 0.05 * 0.05 / 120;  // 0.05 mm per frame
    sim.marker_noise_mm = 0.0005;
    std::vector<bool> hidden;
    const Recording rec = OccludeFourth(SimulateRigidBody(sim), seed, &hidden);
    const BodyMotion b = FitRigidBody(rec, Body());
    ASSERT_EQ(b.visible_sets.size(), 2U);
    for (size_t a = 0; a < 3; ++a) {
      EXPECT_NEAR(b.visible_sets[1].measured_gain[a], 1, 0.08);
      EXPECT_NEAR(b.visible_sets[1].origin_measured_gain[a], 1, 0.08);
    }
    EXPECT_GT(b.visible_sets[1].predicted_gain[0], 10);
    // No orientation warning; fit_rms (marker noise only) still steps with the visibility.
    ASSERT_EQ(b.warnings.size(), 1U);
    ExpectFitRmsLevelWarning(b.warnings[0], "0.82 times with 3");
  }
}

// A well spread body losing any one marker in 10 % of frames raises its noise by less than
// 5 %: no warning, every gain below 1.6, and the sets counted without a measurement say NaN.
TEST(VisibleSets, AWideBodyLosingAMarkerDoesNotWarn) {
  RigidBodySimulation sim = ThinBody(3, 0);
  sim.shape_mm = {{-50, -40, -20}, {50, -40, 20}, {-40, 50, 20}, {45, 45, -20}};
  const Recording full = SimulateRigidBody(sim);
  std::vector<bool> hidden;
  Recording rec = OccludeFourth(full, 3, &hidden);
  // And B1 once, alone, in a frame where B4 is seen: a set of one frame, counted, not measured.
  const size_t once_at = size_t(std::find(hidden.begin(), hidden.end(), false) - hidden.begin());
  rec.markers[0].x[once_at] = NAN;
  rec.markers[0].flags[once_at] = 0;
  const BodyMotion b = FitRigidBody(rec, Body());
  ASSERT_EQ(b.warnings.size(), 1U);  // not the orientation's, only fit_rms's level
  ExpectFitRmsLevelWarning(b.warnings[0], "0.82 times with 3");
  ASSERT_GE(b.visible_sets.size(), 3U);
  for (const VisibleSet& s : b.visible_sets) {
    for (size_t a = 0; a < 3; ++a) EXPECT_LT(s.predicted_gain[a], 1.6);
  }
  const VisibleSet& once = b.visible_sets.back();
  EXPECT_EQ(once.frames, 1);
  EXPECT_EQ(once.markers, (std::vector<std::string>{"B2", "B3", "B4"}));
  EXPECT_TRUE(std::isnan(once.measured_gain[0]));
}

// fit_rms's level with k markers is sigma sqrt((3k - 6) / k): measured over the frames of each
// set it matches (so the warning's ratio is right), and the warning comes only where the level
// moves by more than 5 % in at least 1 % of the frames: not for 9 of 10 markers (0.986), not
// for 0.5 % of the frames, with --body-min-markers 4 not at all.
TEST(VisibleSets, FitRmsLevelFollowsTheMarkerCountAndWarnsOnlyWhereItMatters) {
  const auto rms_level = [](const BodyMotion& b, const std::vector<bool>& hidden, bool partial) {
    double sum_sq = 0;
    int64_t n = 0;
    for (size_t k = 0; k < b.fit_rms_mm.size(); ++k) {
      if (hidden[k] != partial || std::isnan(b.fit_rms_mm[k])) continue;
      sum_sq += b.fit_rms_mm[k] * b.fit_rms_mm[k];
      ++n;
    }
    return std::sqrt(sum_sq / double(n));
  };
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    std::vector<bool> hidden;
    const Recording rec = OccludeFourth(SimulateRigidBody(ThinBody(seed, 0)), seed, &hidden);
    const BodyMotion b = FitRigidBody(rec, Body());
    EXPECT_NEAR(rms_level(b, hidden, false) / kMarkerNoiseMm, std::sqrt(6.0 / 4), 0.02);
    EXPECT_NEAR(rms_level(b, hidden, true) / kMarkerNoiseMm, 1.0, 0.03);
    EXPECT_TRUE(FitRigidBody(rec, Body(4)).warnings.empty());
  }
  // Ten markers, one of them hidden in 10 % of the frames: 0.986 of the level, no warning.
  RigidBodySimulation ten = ThinBody(5, 0);
  ten.shape_mm.clear();
  for (int i = 0; i < 10; ++i) {
    const double a = 2 * std::numbers::pi * i / 10;
    ten.shape_mm.push_back({60 * std::cos(a), 60 * std::sin(a), 10.0 * (i % 3)});
  }
  std::vector<bool> hidden;
  const Recording rec10 = OccludeFourth(SimulateRigidBody(ten), 5, &hidden);
  BodyDefinition b10{"B", {}};
  for (int i = 1; i <= 10; ++i) b10.markers.push_back("B" + std::to_string(i));
  for (const std::string& w : FitRigidBody(rec10, b10).warnings) {
    EXPECT_EQ(w.find("fit_rms"), std::string::npos) << w;
  }
  // Four markers, B4 hidden in 0.5 % of the frames (one run): no warning.
  Recording rare = SimulateRigidBody(ThinBody(6, 0));
  for (size_t k = 1000; k < 1000 + rare.frames / 200; ++k) {
    rare.markers[3].x[k] = rare.markers[3].y[k] = rare.markers[3].z[k] = NAN;
    rare.markers[3].flags[k] = 0;
  }
  for (const std::string& w : FitRigidBody(rare, Body()).warnings) {
    EXPECT_EQ(w.find("fit_rms"), std::string::npos) << w;
  }
}

// --body-min-markers: 3 to each body's count, or 'all'; anything else names the flag.
// An outside tester's body: B1-B3 on one line, B4 off it. Frames without B4 have 3 valid
// markers but no rotation about the line: gaps, as before, but now counted and warned about
// (they vanished silently, below_min_frames 0).
TEST(VisibleSets, FramesWhoseValidMarkersAreCollinearAreCountedAndWarned) {
  RigidBodySimulation sim = ThinBody(11, 1e-3);
  sim.shape_mm = {{-50, 0, 0}, {50, 0, 0}, {10, 0, 0}, {0, 45, 8}};
  std::vector<bool> hidden;
  const Recording rec = OccludeFourth(SimulateRigidBody(sim), 11, &hidden);
  const int64_t without_b4 = std::count(hidden.begin(), hidden.end(), true);
  const BodyMotion m = FitRigidBody(rec, Body());
  EXPECT_EQ(m.collinear_frames, without_b4);
  EXPECT_EQ(m.fitted_frames, int64_t(rec.frames) - without_b4);
  EXPECT_EQ(m.below_min_frames, 0);
  const auto warned = std::find_if(m.warnings.begin(), m.warnings.end(), [](const auto& w) {
    return w.find("collinear") != std::string::npos;
  });
  ASSERT_NE(warned, m.warnings.end()) << "no warning about the collinear frames";
  EXPECT_NE(warned->find(std::to_string(without_b4) + " frames"), std::string::npos) << *warned;
  for (size_t k = 0; k < rec.frames; ++k) {
    ASSERT_EQ(std::isnan(m.rx_rad[k]), bool(hidden[k])) << "frame " << k;
  }
  // The whole body visible: nothing to count or warn.
  const BodyMotion full = FitRigidBody(SimulateRigidBody(sim), Body());
  EXPECT_EQ(full.collinear_frames, 0);
  for (const std::string& w : full.warnings) EXPECT_EQ(w.find("collinear"), std::string::npos) << w;
}

TEST(VisibleSets, MinMarkersWordsAreChecked) {
  report::SpecArgs args;
  args.bodies = {"A=M1,M2,M3,M4", "C=M5,M6,M7"};
  EXPECT_EQ(report::BuildSpec(args).bodies.at(0).min_markers, 3U);
  args.body_min_markers = "all";
  const AnalysisSpec all = report::BuildSpec(args);
  EXPECT_EQ(all.bodies.at(0).min_markers, 4U);
  EXPECT_EQ(all.bodies.at(1).min_markers, 3U);
  for (const char* bad : {"2", "65", "4x", "", "four", "-3"}) {
    args.body_min_markers = bad;
    try {
      report::BuildSpec(args);
      ADD_FAILURE() << bad;
    } catch (const SpecError& e) {
      EXPECT_NE(std::string(e.what()).find("--body-min-markers"), std::string::npos) << e.what();
    }
  }
  args.body_min_markers = "4";
  try {
    report::BuildSpec(args);
    ADD_FAILURE() << "body C has 3 markers";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("body 'C' has only 3 markers"), std::string::npos)
        << e.what();
  }
  const Recording rec = SimulateRigidBody(ThinBody(1, 0));
  EXPECT_THROW(FitRigidBody(rec, Body(5)), SpecError);
}

}  // namespace
}  // namespace mocapnoise
