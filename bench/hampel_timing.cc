// Hampel throughput on a 9 h, 120 Hz channel (3 888 000 samples) with the default window
// (±1 s, 241 samples) against the physical baseline of the same bytes (a memcpy), best of
// REPEATS runs each, in one process, in CPU seconds of the thread (per core). Usage: hampel_timing
// [SAMPLES] [REPEATS] [WINDOW_S] Prints one JSON line.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "bench_rng.h"
#include "mocapnoise/signal.h"
#include "thread_cpu_time.h"

namespace {
double Now() { return ThreadCpuSeconds(); }
}  // namespace

int main(int argc, char** argv) {
  const size_t n = argc > 1 ? std::stoul(argv[1]) : 3888000;
  const int repeats = argc > 2 ? std::stoi(argv[2]) : 3;
  mocapnoise::HampelOptions opt;
  if (argc > 3) opt.window_s = std::stod(argv[3]);
  // White + random walk in mm with 0.1 % spikes (a static marker with ghost samples).
  std::vector<double> y(n);
  BenchRng rng(20191008);
  double walk = 0;
  for (size_t i = 0; i < n; ++i) {
    const double g = rng.Normal();
    walk += 1e-4 * g;
    y[i] = 0.02 * g + walk + (rng.Uniform() < 1e-3 ? 1.0 : 0.0);
  }
  double hampel = 1e300, copy = 1e300;
  int64_t replaced = 0;
  std::vector<double> work(n);
  for (int r = 0; r < repeats; ++r) {
    double t0 = Now();
    std::memcpy(work.data(), y.data(), n * sizeof(double));
    copy = std::min(copy, Now() - t0);
    t0 = Now();
    replaced = mocapnoise::HampelFilter(work, 120.0, opt);
    hampel = std::min(hampel, Now() - t0);
  }
  std::printf(
      "{\"samples\": %zu, \"window_samples\": %lld, \"hampel_s\": %.4f, \"Msamples_per_s\": %.2f, "
      "\"replaced\": %lld, \"memcpy_s\": %.5f, \"memcpy_GBps\": %.2f}\n",
      n, static_cast<long long>(2 * std::llround(opt.window_s * 120.0) + 1), hampel,
      double(n) / hampel / 1e6, static_cast<long long>(replaced), copy,
      double(n * sizeof(double)) / copy / 1e9);
}
