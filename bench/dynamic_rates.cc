// Acceptance 2 of issue 13 in full: white noise at 120 Hz through Analyze --dynamic 600 (step
// 150 s). 20 seeds of 6 h whose sigma grows x1.5 at a time drawn per seed in 1 h .. 5 h: the
// share whose strongest change point is within one step; 20 seeds of stationary 24 h: the false
// change points. Usage: dynamic_rates [SEEDS] [STATIONARY_H]. Prints one JSON line.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"

namespace {
using namespace mocapnoise;
constexpr double kRateHz = 120;

Recording White(double duration_s, double change_s, double factor, uint64_t seed) {
  NoiseModel model;
  model.h_0 = 2e-4;
  const auto n = int64_t(std::llround(duration_s * kRateHz));
  std::vector<double> y = SimulateSeries(model, n, 1 / kRateHz, seed);
  for (int64_t i = int64_t(std::ceil(change_s * kRateHz)); i < n; ++i) y[size_t(i)] *= factor;
  Recording rec;
  rec.format = RecordingFormat::kSimulated;
  rec.rate_hz = kRateHz;
  rec.frames = size_t(n);
  rec.columns.push_back({"series", std::move(y), "mm", 0});
  return rec;
}
}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::stoi(argv[1]) : 20;
  const double stationary_h = argc > 2 ? std::stod(argv[2]) : 24;
  AnalysisSpec spec;
  spec.dynamic = DynamicOptions{600, {}};
  const auto t0 = std::chrono::steady_clock::now();
  int located = 0, extra = 0, false_points = 0;
  double worst_error_s = 0;
  Rng times(7);
  for (int s = 1; s <= seeds; ++s) {
    const double change_s = 3600 + times.Uniform() * 4 * 3600;
    ProgressSink sink;
    const AnalysisResult r = Analyze(White(6 * 3600, change_s, 1.5, uint64_t(s)), spec, sink);
    const DynamicResult& d = *r.channels[0].dynamic;
    const ChangePoint* best = nullptr;
    for (const ChangePoint& c : d.change_points) {
      if (!best || std::abs(c.z) > std::abs(best->z)) best = &c;
    }
    if (best) {
      const double error_s = std::abs(best->t_s - change_s);
      worst_error_s = std::max(worst_error_s, error_s);
      located += error_s <= d.step_s ? 1 : 0;
      extra += int(d.change_points.size()) - 1;
    }
  }
  for (int s = 1; s <= seeds; ++s) {
    ProgressSink sink;
    const AnalysisResult r =
        Analyze(White(stationary_h * 3600, 0, 1, 1000 + uint64_t(s)), spec, sink);
    false_points += int(r.channels[0].dynamic->change_points.size());
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "{\"seeds\": %d, \"located_within_one_step\": %.3f, \"worst_location_error_s\": %.1f, "
      "\"step_s\": 150, \"extra_change_points\": %d, \"stationary_h\": %g, "
      "\"false_change_points\": %d, \"false_per_record\": %.3f, \"wall_s\": %.1f}\n",
      seeds, double(located) / seeds, worst_error_s, extra, stationary_h, false_points,
      double(false_points) / seeds, wall_s);
}
