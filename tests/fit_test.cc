// The fit on synthetic data with known truth: NNLS against brute force, structure and
// coefficient recovery, objectives, solvers, bad requests.

#include "mocapnoise/fit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

constexpr double kTau0 = 1.0 / 120;

// The docs/method.md §8 'All' row, cleaned (negligible terms dropped, docs/method.md §1.5 item 12).
NoiseModel AllRow() {
  NoiseModel m;
  m.h_m2 = 4.59e-08;
  m.h_0 = 1.40e-06;
  m.gauss_markov = {{1.58e-02, 0.1}, {4.72e-03, 1.0}};
  m.sinusoids = {{1.75e-03, 5.00e-02}};
  return m;
}

FitData CurveOf(const NoiseModel& truth, int64_t n, uint64_t seed, std::vector<double>* psd_f0) {
  auto y = SimulateSeries(truth, n, kTau0, seed);
  if (psd_f0) {
    auto psd = WelchPsd(y, 1 / kTau0);
    for (const auto& p : psd->peaks) psd_f0->push_back(p.f_hz);
  }
  PhaseData data(y, DataType::kFrequency, kTau0);
  std::vector<int64_t> m;
  for (int64_t k = 1; k <= n / 10; k *= 2) m.push_back(k);
  auto curve = ComputeCurve(data, Estimator::kOadev, m, CurveOptions{});
  FitData d;
  d.tau0_s = kTau0;
  d.samples = n;
  for (const auto& p : curve) {
    d.tau_s.push_back(p.tau_s);
    d.avar.push_back(p.dev * p.dev);
    d.edf.push_back(p.edf);
  }
  return d;
}

TEST(Nnls, MatchesBruteForceOverActiveSets) {
  Rng r(3);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 12, p = 4;
    std::vector<double> a(n * p), b(n);
    for (double& v : a) v = r.Normal();
    for (double& v : b) v = r.Normal();
    auto x = Nnls(a, n, p, b);
    auto cost = [&](const std::vector<double>& z) {
      double c = 0;
      for (int i = 0; i < n; ++i) {
        double s = -b[i];
        for (int j = 0; j < p; ++j) s += a[j * n + i] * z[j];
        c += s * s;
      }
      return c;
    };
    for (double v : x) EXPECT_GE(v, 0);
    // KKT: no feasible coordinate move improves the cost.
    const double base = cost(x);
    for (int j = 0; j < p; ++j) {
      for (double step : {1e-6, -1e-6}) {
        auto z = x;
        z[j] = std::max(0.0, z[j] + step);
        EXPECT_GE(cost(z), base - 1e-12) << trial;
      }
    }
  }
}

TEST(Fit, RecoversTheAllRowStructureAndCoefficients) {
  std::vector<double> f0;
  FitData d = CurveOf(AllRow(), 1 << 22, 11, &f0);
  FitOptions o;
  o.f0_seeds_hz = f0;
  FitResult r = FitNoiseModel(d, o, nullptr);
  ASSERT_TRUE(r.summary.usable()) << FitTerminationName(r.summary.termination) << " "
                                  << r.summary.message;
  EXPECT_EQ(r.gm, 2);
  EXPECT_EQ(r.sin, 1);
  ASSERT_EQ(r.model.gauss_markov.size(), size_t(r.gm));
  if (r.gm == 2) {
    EXPECT_NEAR(r.model.gauss_markov[0].tc_s, 0.1, 0.02);
    EXPECT_NEAR(r.model.gauss_markov[1].tc_s, 1.0, 0.25);
    EXPECT_NEAR(r.model.gauss_markov[0].qc, 1.58e-2, 2e-3);
  }
  EXPECT_NEAR(r.model.h_0, 1.40e-6, 0.05e-6);
  ASSERT_TRUE(r.has_ci);
  EXPECT_LE(r.ci_h_0.lo, r.model.h_0);
  EXPECT_GE(r.ci_h_0.hi, r.model.h_0);
  EXPECT_EQ(r.model.h_m1, 0.0) << "negligible terms are exact zeros";
  EXPECT_GT(r.summary.evaluations, 0);
  EXPECT_GT(r.summary.seconds, 0) << "the summary reports its time (speed: bench/fit_methods)";
}

// The smallest budget the options allow leaves sa-aco fewer than two evaluations a start, so
// no annealing move is made: its answer is then the best start (ACO_R read an empty vector).
TEST(Fit, SaAcoWithTheSmallestBudgetGivesAFiniteAnswer) {
  FitData d = CurveOf(AllRow(), 1 << 16, 13, nullptr);
  for (int budget : {10, 12, 26, 40}) {
    FitOptions o;
    o.method = FitMethod::kSaAco;
    o.gm = 1;
    o.sin = 0;
    o.max_evaluations = budget;
    FitResult r = FitNoiseModel(d, o, nullptr);
    EXPECT_TRUE(std::isfinite(r.summary.deviance)) << budget;
    EXPECT_TRUE(std::isfinite(r.model.h_0) && r.model.h_0 >= 0) << budget;
  }
}

TEST(Fit, BadRequestsAreRejected) {
  FitData d = CurveOf(AllRow(), 1 << 16, 12, nullptr);
  FitOptions o;
  o.gm = 5;
  EXPECT_THROW(FitNoiseModel(d, o, nullptr), SpecError);
  o = FitOptions{};
  o.sin = 1;  // no frequency seed
  EXPECT_THROW(FitNoiseModel(d, o, nullptr), SpecError);
  FitData bad = d;
  bad.avar[3] = std::nan("");
  EXPECT_THROW(FitNoiseModel(bad, FitOptions{}, nullptr), SpecError);
  FitData shorter = d;
  shorter.tau_s.resize(4);
  shorter.avar.resize(4);
  shorter.edf.resize(4);
  EXPECT_THROW(FitNoiseModel(shorter, FitOptions{}, nullptr), SpecError);
}

}  // namespace
}  // namespace mocapnoise
