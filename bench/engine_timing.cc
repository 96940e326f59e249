// Times OADEV and MDEV on octave taus of a long recording for bench/compare_numpy.py.
// Usage: engine_timing FILE.f64 RATE_HZ ESTIMATOR [THREADS]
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
  std::vector<double> y;
  y.reserve(size_t(in.tellg()) / 8 + 1);  // room for the extra phase point
  y.resize(size_t(in.tellg()) / 8);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(y.data()), std::streamsize(y.size() * 8));
  const double tau0 = 1.0 / std::stod(argv[2]);
  auto e = ParseEstimator(argv[3]);
  const int threads = argc > 4 ? std::stoi(argv[4]) : 1;
  auto start = std::chrono::steady_clock::now();
  PhaseData data(std::move(y), DataType::kFrequency, tau0);  // in place, as Analyze does
  const double phase_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<int64_t> m = TauGrid{}.Factors(*e, data.phase_points(), tau0);
  std::vector<double> dev;
  for (const VarianceEstimate& v : EstimateVariances(data, *e, m, threads)) {
    dev.push_back(std::sqrt(v.variance));
  }
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
      seconds, phase_s, hwm_kib / 1024.0, m.size());
  for (size_t i = 0; i < dev.size(); ++i) std::printf("%s%.17g", i ? ", " : "", dev[i]);
  std::printf("]}\n");
}
