// The cost of the bounds and of noise identification beside the estimator they annotate
// (issue 11 goal 2): on a 9 h, 120 Hz channel (3 888 000 samples), octave taus, one thread,
// best of REPEATS in CPU seconds:
//   estimator  EstimateVariances alone;
//   bounds     ComputeCurve with alpha fixed (EDF and chi-square bounds, no identification);
//   default    ComputeCurve identifying alpha (on octaves, held across tau);
//   shared     two curves (OADEV, MDEV) sharing one NoiseIdCache, against two without.
// Usage: noise_id_timing [SAMPLES] [REPEATS]. Prints one JSON line.

#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "mocapnoise/stability.h"
#include "thread_cpu_time.h"

namespace {
double Cpu() { return ThreadCpuSeconds(); }
double Best(int repeats, const std::function<void()>& f) {
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = Cpu();
    f();
    best = std::min(best, Cpu() - t0);
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace mocapnoise;
  const size_t n = argc > 1 ? std::stoul(argv[1]) : 3888000;
  const int repeats = argc > 2 ? std::stoi(argv[2]) : 3;
  std::vector<double> y(n);
  uint64_t s = 42;
  double walk = 0;
  for (double& v : y) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    const double u = double(s >> 11) * 0x1.0p-53 - 0.5;
    walk += 1e-3 * u;
    v = u + walk;
  }
  const double tau0 = 1.0 / 120;
  const PhaseData data(y, DataType::kFrequency, tau0, 1);
  const std::vector<int64_t> m = TauGrid{}.Factors(Estimator::kOadev, data.phase_points(), tau0);
  CurveOptions fixed;
  fixed.threads = 1;
  fixed.fixed_alpha = 0;
  CurveOptions ident = fixed;
  ident.fixed_alpha.reset();
  const double est = Best(repeats, [&] { EstimateVariances(data, Estimator::kOadev, m, 1); });
  const double bounds = Best(repeats, [&] { ComputeCurve(data, Estimator::kOadev, m, fixed); });
  const double def = Best(repeats, [&] { ComputeCurve(data, Estimator::kOadev, m, ident); });
  const double two = Best(repeats, [&] {
    ComputeCurve(data, Estimator::kOadev, m, ident);
    ComputeCurve(data, Estimator::kMdev, m, ident);
  });
  const double two_est = Best(repeats, [&] {
    EstimateVariances(data, Estimator::kOadev, m, 1);
    EstimateVariances(data, Estimator::kMdev, m, 1);
  });
  const double shared = Best(repeats, [&] {
    NoiseIdCache ids;
    ComputeCurve(data, Estimator::kOadev, m, ident, &ids);
    ComputeCurve(data, Estimator::kMdev, m, ident, &ids);
  });
  std::printf(
      "{\"samples\": %zu, \"taus\": %zu, \"estimator_s\": %.4f, \"curve_fixed_alpha_s\": %.4f, "
      "\"curve_identified_s\": %.4f, \"id_plus_bounds_over_estimator\": %.2f, "
      "\"two_estimators_s\": %.4f, \"two_curves_s\": %.4f, \"two_curves_shared_ids_s\": %.4f}\n",
      n, m.size(), est, bounds, def, (def - est) / est, two_est, two, shared);
}
