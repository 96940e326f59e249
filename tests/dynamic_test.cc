// Dynamic Allan deviation (issue 13 item 4, acceptance 2): a noise change located to one step
// over many seeds, a stationary record kept quiet, and each window equal to `analyze` of that
// stretch written out as its own file and read back by the real reader.

#include "mocapnoise/dynamic.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 120;
constexpr double kWhiteH0 = 2e-4;  // mm^2 s: sigma = sqrt(h0 rate / 2) = 0.11 mm at 120 Hz

// White noise of `duration_s` whose sigma is `factor` times larger from change_s on.
Recording WhiteRecord(double duration_s, double change_s, double factor, uint64_t seed) {
  NoiseModel model;
  model.h_0 = kWhiteH0;
  const auto n = int64_t(std::llround(duration_s * kRateHz));
  std::vector<double> y = SimulateSeries(model, n, 1 / kRateHz, seed);
  for (int64_t i = int64_t(std::ceil(change_s * kRateHz)); i < n; ++i) y[size_t(i)] *= factor;
  Recording rec;
  rec.path = "white-" + std::to_string(seed);
  rec.format = RecordingFormat::kSimulated;
  rec.rate_hz = kRateHz;
  rec.frames = size_t(n);
  rec.columns.push_back({"series", std::move(y), "mm", 0});
  return rec;
}

AnalysisSpec DynamicSpec(double window_s, std::optional<double> step_s = {}) {
  AnalysisSpec spec;
  spec.dynamic = DynamicOptions{window_s, step_s};
  return spec;
}

// Equal to 1e-12 relative, or the same infinity (an upper bound at very few degrees of freedom).
void ExpectSame(double a, double b, const std::string& what) {
  if (std::isinf(b)) {
    EXPECT_EQ(a, b) << what;
  } else {
    EXPECT_NEAR(a, b, 1e-12 * std::abs(b)) << what;
  }
}

const DynamicResult& OnlyDynamic(const AnalysisResult& r) {
  EXPECT_EQ(r.channels.size(), 1u);
  EXPECT_TRUE(r.channels.at(0).dynamic.has_value());
  return *r.channels.at(0).dynamic;
}

// Acceptance 2: sigma x1.5 at a time drawn per seed in a 6 h record, 10 min windows every
// 2.5 min: the strongest change point is within one step of the truth in >= 95 % of 20 seeds
// (and the record has no other change point).
TEST(DynamicAdev, LocatesASigmaChangeWithinOneStep) {
  const AnalysisSpec spec = DynamicSpec(600);
  int located = 0, extra = 0;
  std::string missed;
  Rng times(7);
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const double change_s = 3600 + times.Uniform() * 4 * 3600;  // 1 h .. 5 h
    ProgressSink sink;
    const AnalysisResult r = Analyze(WhiteRecord(6 * 3600, change_s, 1.5, seed), spec, sink);
    const DynamicResult& d = OnlyDynamic(r);
    ASSERT_EQ(d.step_s, 150);
    const ChangePoint* best = nullptr;
    for (const ChangePoint& c : d.change_points) {
      if (!best || std::abs(c.z) > std::abs(best->z)) best = &c;
    }
    if (best && std::abs(best->t_s - change_s) <= d.step_s) {
      ++located;
      // The size of the change: ADEV ratio 1.5 at the strongest tau, within its noise.
      EXPECT_GT(best->z, 0) << "seed " << seed;
      EXPECT_NEAR(best->ratio, 1.5, 0.15) << "seed " << seed << " tau " << best->tau_s;
    } else {
      missed += " seed " + std::to_string(seed) + ": at " + std::to_string(change_s) + " s, " +
                (best ? "found " + std::to_string(best->t_s) + " s;" : "none found;");
    }
    extra += std::max(0, int(d.change_points.size()) - 1);
  }
  EXPECT_GE(located, 19) << located << " of 20 located within one step;" << missed;
  EXPECT_LE(extra, 1) << "change points besides the true one over 20 seeds";
}

// Acceptance 2: stationary white noise stays quiet. Here 20 seeds of 6 h (the full 20 x 24 h
// run is bench/dynamic_rates, which prints both rates).
TEST(DynamicAdev, StationaryRecordsStayQuiet) {
  const AnalysisSpec spec = DynamicSpec(600);
  int false_points = 0;
  for (uint64_t seed = 101; seed <= 120; ++seed) {
    ProgressSink sink;
    const AnalysisResult r = Analyze(WhiteRecord(6 * 3600, 0, 1, seed), spec, sink);
    const DynamicResult& d = OnlyDynamic(r);
    EXPECT_GT(d.tests, 1000);
    EXPECT_GT(d.z_threshold, 4);
    false_points += int(d.change_points.size());
  }
  EXPECT_LE(false_points, 1) << "false change points in 20 stationary records";
}

// TOTDEV's EDF at short tau overstates the spread between windows (an outside tester saw 11
// of 48 stationary channels fire with totdev first): the test runs on the next estimator.
TEST(DynamicAdev, TheChangeTestDoesNotRunOnTotdev) {
  AnalysisSpec spec = DynamicSpec(600);
  spec.estimators = {Estimator::kTotdev, Estimator::kOadev};
  ProgressSink sink;
  const AnalysisResult r = Analyze(WhiteRecord(2 * 3600, 0, 1, 7), spec, sink);
  EXPECT_EQ(OnlyDynamic(r).tested, Estimator::kOadev);
  EXPECT_TRUE(OnlyDynamic(r).change_points.empty());
}

// Paulson's approximation against closed-form F quantiles: F(10, 10) upper 1 % point is
// 4.849 (Abramowitz & Stegun Table 26.9), F(inf-like) via the chi-square.
TEST(DynamicAdev, ChangeZMatchesFQuantiles) {
  EXPECT_NEAR(VarianceChangeZ(4.849, 10, 1, 10), 2.326, 0.03);
  EXPECT_NEAR(VarianceChangeZ(1, 10, 4.849, 10), -2.326, 0.03);
  EXPECT_NEAR(VarianceChangeZ(2.978, 10, 1, 10), 1.645, 0.03);  // upper 5 %
  EXPECT_EQ(VarianceChangeZ(1, 50, 1, 50), VarianceChangeZ(1, 50, 1, 50));
  EXPECT_NEAR(VarianceChangeZ(1, 50, 1, 50), 0, 1e-12);
}

// Every window of the dynamic analysis equals `analyze` of that stretch written as its own
// Vicon CSV and read back, with occlusions (gaps) and a gross event the Hampel filter replaces.
TEST(DynamicAdev, WindowEqualsAnalyzeOfTheCutOutFile) {
  SimulationOptions so;
  so.duration_s = 1200;
  so.markers = 2;
  so.seed = 11;
  NoiseModel model;
  model.h_0 = kWhiteH0;
  model.h_m2 = 1e-6;
  model.gauss_markov.push_back({0.02, 5});
  Recording sim = SimulateRecording(model, so);
  for (size_t f = 40000; f < 40300; ++f) {  // an occlusion of 2.5 s inside window 3 or so
    sim.markers[0].x[f] = sim.markers[0].y[f] = sim.markers[0].z[f] = NAN;
    sim.markers[0].flags[f] = 0;
  }
  sim.markers[1].x[50000] += 25;  // a crump: a gross event in marker 2
  const auto dir =
      std::filesystem::temp_directory_path() / ("dynamic_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string whole = (dir / "whole.csv").string();
  WriteViconCsv(sim, whole);
  AnalysisSpec spec = DynamicSpec(300, 75);
  spec.estimators = {Estimator::kOadev, Estimator::kMdev};
  spec.channels = {"M1.x", "M2.x", "dist(M1,M2)"};
  ProgressSink sink;
  const AnalysisResult all = Analyze(ReadRecording(whole), spec, sink);
  ASSERT_EQ(all.channels.size(), 3u);
  const DynamicResult& m2 = *all.channels[1].dynamic;
  ASSERT_EQ(m2.gross_events_total, 1);
  EXPECT_NEAR(m2.gross_events[0].t_start_s, 50000 / kRateHz, 1e-9);
  AnalysisSpec plain = spec;
  plain.dynamic.reset();
  int compared = 0;
  for (size_t w = 0; w < all.channels[0].dynamic->windows.size(); ++w) {
    const DynamicWindow& win0 = all.channels[0].dynamic->windows[w];
    Recording cut = sim;
    const auto first = size_t(win0.first_sample);
    const auto n = size_t(all.channels[0].dynamic->plan.window_samples);
    for (MarkerTrack& m : cut.markers) {
      auto slice = [&](auto& v) {
        v = std::vector(v.begin() + long(first), v.begin() + long(first + n));
      };
      slice(m.x);
      slice(m.y);
      slice(m.z);
      slice(m.flags);
    }
    cut.frames = n;
    const std::string part = (dir / ("window" + std::to_string(w) + ".csv")).string();
    WriteViconCsv(cut, part);
    const AnalysisResult one = Analyze(ReadRecording(part), plain, sink);
    for (size_t c = 0; c < 3; ++c) {
      const DynamicWindow& win = all.channels[c].dynamic->windows[w];
      ASSERT_EQ(win.curves.size(), one.channels[c].curves.size()) << "window " << w;
      EXPECT_EQ(win.valid, one.channels[c].valid);
      for (size_t e = 0; e < win.curves.size(); ++e) {
        const auto& a = win.curves[e].second;
        const auto& b = one.channels[c].curves[e].second;
        ASSERT_EQ(a.size(), b.size());
        for (size_t k = 0; k < a.size(); ++k) {
          EXPECT_EQ(a[k].m, b[k].m);
          EXPECT_EQ(a[k].terms, b[k].terms);
          EXPECT_EQ(a[k].alpha, b[k].alpha);
          const std::string at = "channel " + std::to_string(c) + " window " + std::to_string(w) +
                                 " m " + std::to_string(a[k].m);
          ExpectSame(a[k].dev, b[k].dev, at);
          ExpectSame(a[k].edf, b[k].edf, at);
          ExpectSame(a[k].lo, b[k].lo, at);
          ExpectSame(a[k].hi, b[k].hi, at);
          ++compared;
        }
      }
    }
  }
  EXPECT_GT(compared, 13 * 3 * 2 * 10);
  std::filesystem::remove_all(dir);
}

TEST(DynamicAdev, RefusesWindowsThatDoNotFit) {
  const Recording rec = WhiteRecord(120, 0, 1, 3);
  ProgressSink sink;
  auto message = [&](const AnalysisSpec& spec) {
    try {
      Analyze(rec, spec, sink);
    } catch (const SpecError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(
      message(DynamicSpec(300)).find("longer than the record, 120 s (14400 samples at 120 Hz)"),
      std::string::npos)
      << message(DynamicSpec(300));
  EXPECT_NE(message(DynamicSpec(60, 0)).find("the step must be a positive"), std::string::npos);
  EXPECT_NE(message(DynamicSpec(60, 90)).find("must not exceed the window"), std::string::npos);
  EXPECT_NE(message(DynamicSpec(60, 1)).find("less than 1/16 of the window"), std::string::npos);
  EXPECT_NE(message(DynamicSpec(0.05)).find("it needs at least 16"), std::string::npos);
  EXPECT_NE(message(DynamicSpec(NAN)).find("positive number of seconds"), std::string::npos);
}

}  // namespace
}  // namespace mocapnoise
