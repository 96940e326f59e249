// Google Benchmark: estimators on 3 888 000 samples (9 h at 120 Hz), one tau per run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "mocapnoise/stability.h"

namespace {
const std::vector<double>& Data() {
  static const std::vector<double> y = [] {
    std::vector<double> v(3888000);
    uint64_t s = 42;
    for (double& x : v) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      x = double(s >> 11) * 0x1.0p-53 - 0.5;
    }
    return v;
  }();
  return y;
}

void BM_Estimator(benchmark::State& state, mocapnoise::Estimator e) {
  static const mocapnoise::PhaseData data(Data(), mocapnoise::DataType::kFrequency, 1.0 / 120);
  const int64_t m = state.range(0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(mocapnoise::EstimateVariance(data, e, m));
  }
  state.SetItemsProcessed(state.iterations() * int64_t(Data().size()));
}
BENCHMARK_CAPTURE(BM_Estimator, oadev, mocapnoise::Estimator::kOadev)->Arg(1)->Arg(64)->Arg(65536);
BENCHMARK_CAPTURE(BM_Estimator, mdev, mocapnoise::Estimator::kMdev)->Arg(1)->Arg(64)->Arg(65536);
BENCHMARK_CAPTURE(BM_Estimator, totdev, mocapnoise::Estimator::kTotdev)->Arg(64);

void BM_PhaseData(benchmark::State& state) {
  for (auto _ : state) {
    mocapnoise::PhaseData d(Data(), mocapnoise::DataType::kFrequency, 1.0 / 120);
    benchmark::DoNotOptimize(d.x().data());
  }
}
BENCHMARK(BM_PhaseData);
}  // namespace

namespace {
void BM_OctaveCurve(benchmark::State& state, mocapnoise::Estimator e) {
  static const mocapnoise::PhaseData data(Data(), mocapnoise::DataType::kFrequency, 1.0 / 120);
  std::vector<int64_t> m = mocapnoise::TauGrid{}.Factors(e, data.phase_points(), 1.0 / 120);
  for (auto _ : state) {
    benchmark::DoNotOptimize(mocapnoise::EstimateVariances(data, e, m, int(state.range(0))));
  }
}
BENCHMARK_CAPTURE(BM_OctaveCurve, oadev, mocapnoise::Estimator::kOadev)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OctaveCurve, mdev, mocapnoise::Estimator::kMdev)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OctaveCurve, totdev, mocapnoise::Estimator::kTotdev)->Arg(2)->UseRealTime();
}  // namespace
BENCHMARK_MAIN();
