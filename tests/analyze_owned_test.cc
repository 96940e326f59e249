// Analyze(Recording&&), which takes the channels' series over from the recording, gives the
// same result as Analyze(const Recording&), which copies them: every channel selection that
// shares a series (a channel named twice, dist beside its markers' axes, a marker and its
// axis, columns), with Hampel, PSD and noise identification, on many seeds.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/report/result_json.h"

namespace mocapnoise {
namespace {

// Markers at rest with white noise, a few outliers (Hampel has work) and gaps.
Recording Noisy(size_t markers, size_t frames, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  Recording rec;
  rec.rate_hz = 120;
  rec.frames = frames;
  for (size_t p = 0; p < markers; ++p) {
    MarkerTrack m;
    m.label = "M" + std::to_string(p + 1);
    for (size_t f = 0; f < frames; ++f) {
      const bool gap = (f + 3 * p) % 401 < 3;
      const double nan = std::nan("");
      const double spike = f % 997 == p ? 5.0 : 0.0;
      m.x.push_back(gap ? nan : 100.0 * double(p) + noise(rng) + spike);
      m.y.push_back(gap ? nan : -50.0 + noise(rng));
      m.z.push_back(gap ? nan : 900.0 + noise(rng));
      m.flags.push_back(gap ? 0 : kSampleValid);
    }
    rec.markers.push_back(std::move(m));
  }
  SignalColumn column;
  column.name = "temp";
  for (size_t f = 0; f < frames; ++f) column.values.push_back(20.0 + noise(rng));
  rec.columns.push_back(std::move(column));
  return rec;
}

TEST(AnalyzeOwned, TakingTheSeriesOverChangesNothing) {
  const std::vector<std::vector<std::string>> selections = {
      {},
      {"M1.x"},
      {"M1.x", "M1.x"},
      {"M2", "M2.y"},
      {"dist(M1,M2)", "M1.x", "M2.z"},
      {"temp", "M1.y"},
  };
  int compared = 0;
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    for (size_t markers : {size_t(1), size_t(2), size_t(3)}) {
      const Recording rec = Noisy(markers, 6000 + 37 * seed, seed);
      for (const std::vector<std::string>& channels : selections) {
        bool known = true;  // a selection naming M2 needs two markers
        for (const std::string& c : channels) {
          known = known && (markers >= 2 || c.find("M2") == std::string::npos);
        }
        if (!known) continue;
        AnalysisSpec spec;
        spec.channels = channels;
        spec.estimators = {Estimator::kOadev, Estimator::kMdev};
        spec.psd = true;
        spec.threads = 2;
        ProgressSink sink;
        const std::string copied = report::AnalysisToJson(Analyze(rec, spec, sink)).dump();
        Recording owned = rec;
        const std::string moved =
            report::AnalysisToJson(Analyze(std::move(owned), spec, sink)).dump();
        if (channels == std::vector<std::string>{"M1.x"}) {
          // What the move left behind is the point: the series was taken, not copied.
          // NOLINTNEXTLINE(bugprone-use-after-move)
          EXPECT_TRUE(owned.markers[0].x.empty()) << "the series was copied, not taken over";
        }
        EXPECT_EQ(copied, moved) << "seed " << seed << ", " << markers << " markers, "
                                 << channels.size() << " channels";
        ++compared;
      }
    }
  }
  EXPECT_GE(compared, 80);
}

}  // namespace
}  // namespace mocapnoise
