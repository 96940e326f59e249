// Welch PSD with line detection on a 9 h, 120 Hz channel (3 888 000 samples: white noise, a
// random walk and the paper's 0.05 Hz line) against two baselines of the same run: the OADEV
// octave curve of the same channel (the estimator the PSD sits beside in a job) and a memcpy of
// its bytes. Best of REPEATS runs each, in CPU seconds of the thread. Usage:
// psd_timing [SAMPLES] [REPEATS]. Prints one JSON line.

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench_rng.h"
#include "mocapnoise/signal.h"
#include "mocapnoise/stability.h"
#include "thread_cpu_time.h"

int main(int argc, char** argv) {
  const size_t n = argc > 1 ? std::stoul(argv[1]) : 3888000;
  const int repeats = argc > 2 ? std::stoi(argv[2]) : 3;
  constexpr double kRateHz = 120.0;
  std::vector<double> y(n);
  BenchRng rng(20191008);
  double walk = 0;
  for (size_t i = 0; i < n; ++i) {
    const double g = rng.Normal();
    walk += 1e-5 * g;
    y[i] = 0.02 * g + walk + 2e-3 * std::sin(2 * M_PI * 0.05 * double(i) / kRateHz);
  }
  double psd_s = 1e300, oadev_s = 1e300, copy_s = 1e300;
  size_t peaks = 0;
  std::vector<double> work(n);
  for (int r = 0; r < repeats; ++r) {
    double t0 = ThreadCpuSeconds();
    std::memcpy(work.data(), y.data(), n * sizeof(double));
    copy_s = std::min(copy_s, ThreadCpuSeconds() - t0);

    t0 = ThreadCpuSeconds();
    const auto psd = mocapnoise::WelchPsd(y, kRateHz);
    psd_s = std::min(psd_s, ThreadCpuSeconds() - t0);
    if (!psd) {
      std::fprintf(stderr, "psd_timing: no PSD for %zu samples\n", n);
      return 1;
    }
    peaks = psd->peaks.size();

    t0 = ThreadCpuSeconds();
    const mocapnoise::PhaseData data(y, mocapnoise::DataType::kPhase, 1 / kRateHz, 1);
    mocapnoise::TauGrid grid;
    const auto factors =
        grid.Factors(mocapnoise::Estimator::kOadev, data.phase_points(), 1 / kRateHz);
    const auto curve =
        mocapnoise::ComputeCurve(data, mocapnoise::Estimator::kOadev, factors, {}, nullptr);
    oadev_s = std::min(oadev_s, ThreadCpuSeconds() - t0);
    if (curve.empty()) return 1;
  }
  std::printf(
      "{\"samples\": %zu, \"psd_s\": %.4f, \"peaks\": %zu, \"oadev_octave_s\": %.4f, "
      "\"psd_over_oadev\": %.2f, \"memcpy_s\": %.5f, \"psd_over_memcpy\": %.1f}\n",
      n, psd_s, peaks, oadev_s, psd_s / oadev_s, copy_s, psd_s / copy_s);
}
