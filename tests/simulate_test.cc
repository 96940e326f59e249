// The generators against the exact expected AVAR of docs/method.md §1.4/§5: each term alone,
// |ln(measured/theory)| <= z sqrt(2/nu) at 99.9 % per tau on an octave grid.

#include "mocapnoise/simulate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "mocapnoise/error.h"
#include "mocapnoise/model.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

constexpr double kTau0 = 1.0 / 120;
constexpr double kZ = 3.2905;

// AVAR of y = g * w (Kasdin taps for `alpha`, var w = q_d) from the impulse response:
// 1/2 q_d sum_k ((c * g)_k)^2 with c the m-average difference kernel (docs/method.md §5: "test
// against the numeric impulse-response value").
double ImpulseAvar(double alpha, double q_d, int64_t m, int64_t taps) {
  std::vector<double> G(size_t(taps) + 1, 0.0);  // prefix sums of g
  double g = 1;
  for (int64_t k = 0; k < taps; ++k) {
    if (k > 0) g *= (double(k) - 1 - alpha / 2) / double(k);
    G[size_t(k + 1)] = G[size_t(k)] + g;
  }
  auto P = [&](int64_t i) { return i <= 0 ? 0.0 : G[size_t(std::min(i, taps))]; };
  double sum = 0;
  for (int64_t k = 0; k < taps + 2 * m; ++k) {
    // (c*g)_k = (1/m) [sum_{j=m}^{2m-1} g_{k-j} - sum_{j=0}^{m-1} g_{k-j}]
    double later = P(k - m + 1) - P(k - 2 * m + 1);
    double recent = P(k + 1) - P(k - m + 1);
    double v = (later - recent) / double(m);
    sum += v * v;
  }
  return 0.5 * q_d * sum;
}

void ExpectWithinBounds(const NoiseModel& model, int64_t n, int alpha, uint64_t seed,
                        const std::function<double(int64_t)>& theory, int64_t max_m) {
  auto y = SimulateSeries(model, n, kTau0, seed);
  PhaseData data(y, DataType::kFrequency, kTau0);
  std::vector<int64_t> m;
  for (int64_t k = 1; k <= max_m; k *= 2) m.push_back(k);
  CurveOptions opt;
  opt.fixed_alpha = alpha;
  for (const auto& p : ComputeCurve(data, Estimator::kOadev, m, opt)) {
    const double t = theory(p.m);
    EXPECT_LE(std::abs(std::log(p.dev * p.dev / t)), kZ * std::sqrt(2 / p.edf))
        << "m=" << p.m << " measured " << p.dev * p.dev << " theory " << t << " edf " << p.edf;
  }
}

TEST(Simulate, WhiteRandomWalkVioletAndGaussMarkovMatchSampledTheory) {
  ModelGrid grid;
  const int64_t n = 1 << 20;
  NoiseModel white;
  white.h_0 = 1e-6;
  ExpectWithinBounds(
      white, n, 0, 1, [&](int64_t m) { return 1e-6 * WhiteAvar(m * kTau0, grid); }, 4096);
  NoiseModel rw;
  rw.h_m2 = 4.59e-8;
  ExpectWithinBounds(
      rw, n, -2, 2, [&](int64_t m) { return 4.59e-8 * RandomWalkAvar(m * kTau0, grid); }, 4096);
  NoiseModel violet;
  violet.h_2 = 1e-9;
  ExpectWithinBounds(
      violet, n, 2, 3, [&](int64_t m) { return 1e-9 * VioletAvar(m * kTau0, grid); }, 4096);
  for (double tc : {0.01, 0.1, 1.0}) {
    NoiseModel gm;
    gm.gauss_markov = {{1.58e-2, tc}};
    // RW-type EDF where GM dominates (docs/method.md §5 test bounds).
    ExpectWithinBounds(
        gm, n, -2, 4,
        [&](int64_t m) { return 1.58e-2 * 1.58e-2 * GaussMarkovAvar(m * kTau0, tc, grid); }, 4096);
  }
}

TEST(Simulate, FlickerTermsMatchImpulseResponse) {
  const int64_t n = 1 << 20;
  NoiseModel ffm;
  ffm.h_m1 = 1e-7;
  const double qd_ffm = M_PI * 1e-7;
  ExpectWithinBounds(
      ffm, n, -1, 5, [&](int64_t m) { return ImpulseAvar(-1, qd_ffm, m, n); }, 2048);
  NoiseModel fpm;
  fpm.h_1 = 1e-10;
  const double qd_fpm = 1e-10 / (4 * M_PI * kTau0 * kTau0);
  ExpectWithinBounds(
      fpm, n, 1, 6, [&](int64_t m) { return ImpulseAvar(1, qd_fpm, m, n); }, 2048);
  // And the asymptotic link to the model: flicker FM -> 2 ln2 h (1.008x at m = 12, docs/method.md
  // §5).
  ModelGrid grid;
  EXPECT_NEAR(ImpulseAvar(-1, qd_ffm, 128, n) / (1e-7 * FlickerAvar(1, grid)), 1.0, 0.01);
}

TEST(Simulate, SinusoidAndDrift) {
  ModelGrid grid;
  NoiseModel s;
  s.sinusoids = {{1.75e-3, 14.4}};
  auto y = SimulateSeries(s, 1 << 18, kTau0, 7);
  PhaseData data(y, DataType::kFrequency, kTau0);
  for (int64_t m : {1, 2, 3, 5, 64, 997}) {  // m = 1000 would be a zero (f0 tau = 120)
    double theory = 1.75e-3 * 1.75e-3 * SinusoidAvar(m * kTau0, 14.4, grid);
    double v = EstimateVariance(data, Estimator::kOadev, m).variance;
    EXPECT_NEAR(v / theory, 1.0, 0.01) << m;
  }
  NoiseModel d;
  d.drift = 1e-3;
  auto yd = SimulateSeries(d, 10000, kTau0, 8);
  PhaseData dd(yd, DataType::kFrequency, kTau0);
  EXPECT_NEAR(
      EstimateVariance(dd, Estimator::kOadev, 100).variance / (1e-6 * DriftAvar(100 * kTau0, grid)),
      1.0, 1e-9);
}

TEST(Simulate, ReproducibleAndTermsIndependent) {
  NoiseModel m;
  m.h_0 = 1e-6;
  m.gauss_markov = {{1e-2, 0.5}};
  auto a = SimulateSeries(m, 1000, kTau0, 42), b = SimulateSeries(m, 1000, kTau0, 42);
  EXPECT_EQ(a, b);
  // Adding a term leaves the other terms' draws unchanged: the difference is the new term.
  NoiseModel m2 = m;
  m2.drift = 1e-3;
  auto c = SimulateSeries(m2, 1000, kTau0, 42);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(c[i] - a[i], 1e-3 * double(i) * kTau0, 1e-12);
  // A known first draw pins the generator across standard libraries.
  Rng r(1);
  EXPECT_EQ(r.Next(), 0x910A2DEC89025CC1ull);
}

TEST(Simulate, RecordingShapeAndBadOptions) {
  NoiseModel m;
  m.h_0 = 1e-6;
  SimulationOptions o;
  o.duration_s = 10;
  o.markers = 3;
  Recording rec = SimulateRecording(m, o);
  ASSERT_EQ(rec.markers.size(), 3u);
  EXPECT_EQ(rec.frames, 1200u);
  EXPECT_NEAR(rec.markers[1].x[0], 166.5863 - 160.5775, 0.1);
  std::string error;
  o.rate_hz = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THROW(SimulateRecording(m, o), SpecError);
  NoiseModel bad;
  bad.h_0 = std::nan("");
  EXPECT_THROW(SimulateSeries(bad, 10, kTau0, 1), SpecError);
}

}  // namespace
}  // namespace mocapnoise
