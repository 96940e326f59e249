// Uses the installed mocapnoise::core: the OADEV of simulated white FM noise must be finite
// and fall as tau^-1/2 (a factor 1/sqrt(2) per octave, within a loose tolerance).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "mocapnoise/model.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"
#include "mocapnoise/version.h"

int main() {
  using namespace mocapnoise;
  NoiseModel model;
  model.h_0 = 2e-4;  // white FM, mm^2 s
  const double tau0_s = 0.01;
  std::vector<double> y = SimulateSeries(model, 20000, tau0_s, 7);
  PhaseData data(y, DataType::kFrequency, tau0_s, 1);
  const std::vector<int64_t> factors = {1, 2, 4, 8, 16, 32, 64};
  CurveOptions options;
  options.threads = 1;
  std::vector<DeviationPoint> curve = ComputeCurve(data, Estimator::kOadev, factors, options);
  if (curve.size() != factors.size()) {
    std::fprintf(stderr, "expected %zu points, got %zu\n", factors.size(), curve.size());
    return 1;
  }
  for (const DeviationPoint& p : curve) {
    if (!std::isfinite(p.dev) || p.dev <= 0) {
      std::fprintf(stderr, "tau %g s: deviation %g\n", p.tau_s, p.dev);
      return 1;
    }
  }
  // Log-log slope over six octaves: -0.5 for white FM.
  const double slope = std::log(curve.back().dev / curve.front().dev) /
                       std::log(curve.back().tau_s / curve.front().tau_s);
  std::printf("mocapnoise %s: OADEV %g at %g s, %g at %g s, slope %.3f\n", kVersion,
              curve.front().dev, curve.front().tau_s, curve.back().dev, curve.back().tau_s, slope);
  if (std::fabs(slope + 0.5) > 0.1) {
    std::fprintf(stderr, "slope %.3f, expected -0.5 +- 0.1\n", slope);
    return 1;
  }
  return 0;
}
