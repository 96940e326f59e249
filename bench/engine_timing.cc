// Times OADEV and MDEV on octave taus of a long recording for bench/compare_numpy.py.
// Usage: engine_timing FILE.f64 RATE_HZ ESTIMATOR [THREADS] [REPEATS]
// Reads raw little-endian float64 samples, prints one JSON line: seconds, peak RSS, values.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "mocapnoise/stability.h"

int main(int argc, char** argv) {
  using namespace mocapnoise;
  if (argc < 4) {
    std::fprintf(stderr, "usage: engine_timing FILE.f64 RATE_HZ oadev|mdev [THREADS]\n");
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary | std::ios::ate);
  std::vector<double> y(static_cast<size_t>(in.tellg()) / 8);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(y.data()), std::streamsize(y.size() * 8));
  const double tau0 = 1.0 / std::stod(argv[2]);
  auto e = ParseEstimator(argv[3]);
  const int threads = argc > 4 ? std::stoi(argv[4]) : 1;
  // Like the numpy side, which repeats in one Python process: REPEATS runs in this process,
  // each on a fresh copy of the data (copied outside the timing), best one reported.
  const int repeats = argc > 5 ? std::stoi(argv[5]) : 3;
  double seconds = 1e300, phase_s = 0;
  std::vector<double> dev;
  for (int r = 0; r < repeats; ++r) {
    std::vector<double> work;
    work.reserve(y.size() + 1);  // room for the extra phase point
    work.assign(y.begin(), y.end());
    auto start = std::chrono::steady_clock::now();
    PhaseData data(std::move(work), DataType::kFrequency, tau0);  // in place, as Analyze does
    const double p =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::vector<int64_t> m = TauGrid{}.Factors(*e, data.phase_points(), tau0);
    std::vector<double> d;
    for (const VarianceEstimate& v : EstimateVariances(data, *e, m, threads))
      d.push_back(std::sqrt(v.variance));
    const double t =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (t < seconds) {
      seconds = t;
      phase_s = p;
      dev = d;
    }
  }
  // VmHWM (peak resident set of this process image; ru_maxrss would carry the parent's
  // peak across exec).
  double hwm_kib = 0;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmHWM:", 0) == 0) hwm_kib = std::stod(line.substr(6));
  }
  std::printf(
      "{\"seconds\": %.6f, \"phase_seconds\": %.6f, \"peak_rss_mib\": %.1f, \"taus\": %zu, "
      "\"dev\": [",
      seconds, phase_s, hwm_kib / 1024.0, dev.size());
  for (size_t i = 0; i < dev.size(); ++i) std::printf("%s%.17g", i ? ", " : "", dev[i]);
  std::printf("]}\n");
}
