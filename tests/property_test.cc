// Property tests over synthetic data with known truth (docs/method.md §5): slopes within EDF
// bounds, scaling and offset invariance, gap awareness, Hampel bias, chi-square, Welch.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "mocapnoise/analysis.h"
#include "mocapnoise/signal.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

// Rng (simulate.h): splitmix64 + Box-Muller, the same sequence on every standard library.

std::vector<double> White(size_t n, double sigma, uint64_t seed) {
  Rng r(seed);
  std::vector<double> y(n);
  for (double& v : y) v = sigma * r.Normal();
  return y;
}

constexpr double kTau0 = 1.0 / 120;
constexpr double kZ999 = 3.2905;  // two-sided 99.9 % per tau, few (octave) taus

TEST(Properties, WhiteNoiseAdevFallsAsTauToMinusHalf) {
  const double sigma = 7.746e-3;  // docs/method.md §5 worked example: h0 = 1e-6 mm^2 s at 120 Hz
  auto y = White(1 << 18, sigma, 1);
  PhaseData data(y, DataType::kFrequency, kTau0);
  std::vector<int64_t> m;
  for (int64_t k = 1; k <= 4096; k *= 2) m.push_back(k);
  CurveOptions opt;
  opt.fixed_alpha = 0;
  for (Estimator e : {Estimator::kAdev, Estimator::kOadev}) {
    auto curve = ComputeCurve(data, e, m, opt);
    ASSERT_EQ(curve.size(), m.size());
    for (const auto& p : curve) {
      double theory = sigma * sigma / double(p.m);  // h0 / (2 tau)
      EXPECT_LE(std::abs(std::log(p.dev * p.dev / theory)), kZ999 * std::sqrt(2 / p.edf))
          << EstimatorName(e) << " m=" << p.m;
    }
    // Log-log slope of ADEV over the grid.
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& p : curve) {
      double lx = std::log(p.tau_s), ly = std::log(p.dev);
      sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
    }
    double n = double(curve.size());
    double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    EXPECT_NEAR(slope, -0.5, 0.03) << EstimatorName(e);
  }
}

TEST(Properties, RandomWalkAdevRisesAsTauToPlusHalf) {
  // y = cumulative sum of steps with variance q: exact AVAR q (2 m^2 + 1) / (6 m) (docs/method.md
  // §1.4).
  const double q = 1e-8;
  auto steps = White(1 << 18, std::sqrt(q), 2);
  std::vector<double> y(steps.size());
  double acc = 0;
  for (size_t i = 0; i < y.size(); ++i) y[i] = (acc += steps[i]);
  PhaseData data(y, DataType::kFrequency, kTau0);
  std::vector<int64_t> m;
  for (int64_t k = 1; k <= 2048; k *= 2) m.push_back(k);
  CurveOptions opt;
  opt.fixed_alpha = -2;
  auto curve = ComputeCurve(data, Estimator::kOadev, m, opt);
  for (const auto& p : curve) {
    double md = double(p.m);
    double theory = q * (2 * md * md + 1) / (6 * md);
    EXPECT_LE(std::abs(std::log(p.dev * p.dev / theory)), kZ999 * std::sqrt(2 / p.edf)) << p.m;
  }
  double slope =
      std::log(curve.back().dev / curve[4].dev) / std::log(curve.back().tau_s / curve[4].tau_s);
  EXPECT_NEAR(slope, 0.5, 0.1);
}

TEST(Properties, ScalingByKScalesEveryDeviationByK) {
  auto y = White(20000, 0.01, 3);
  for (size_t i = 0; i < y.size(); i += 7) y[i] += 0.003 * std::sin(double(i));
  const double k = 3.7;
  std::vector<double> yk(y);
  for (double& v : yk) v *= k;
  for (DataType t : {DataType::kFrequency, DataType::kPhase}) {
    PhaseData a(y, t, kTau0), b(yk, t, kTau0);
    for (Estimator e : {Estimator::kAdev, Estimator::kOadev, Estimator::kMdev, Estimator::kTdev,
                        Estimator::kHdev, Estimator::kOhdev, Estimator::kTotdev}) {
      for (int64_t m : {1, 3, 16, 100, 1000}) {
        double da = std::sqrt(EstimateVariance(a, e, m).variance);
        double db = std::sqrt(EstimateVariance(b, e, m).variance);
        EXPECT_NEAR(db / (k * da), 1.0, 1e-9) << EstimatorName(e) << " m=" << m;
      }
    }
  }
}

TEST(Properties, AddingAConstantChangesNothing) {
  auto y = White(20000, 0.01, 4);
  std::vector<double> shifted(y);
  for (double& v : shifted) v += 1234.5;  // a marker 1.2 m from the origin
  for (DataType t : {DataType::kFrequency, DataType::kPhase}) {
    PhaseData a(y, t, kTau0), b(shifted, t, kTau0);
    for (Estimator e : {Estimator::kAdev, Estimator::kOadev, Estimator::kMdev, Estimator::kHdev,
                        Estimator::kOhdev, Estimator::kTotdev}) {
      for (int64_t m : {1, 8, 512}) {
        VarianceEstimate va = EstimateVariance(a, e, m), vb = EstimateVariance(b, e, m);
        EXPECT_EQ(va.terms, vb.terms);
        EXPECT_NEAR(std::sqrt(vb.variance / va.variance), 1.0, 1e-7)
            << EstimatorName(e) << " m=" << m;
      }
    }
  }
}

// The multi-tau passes (cache blocks, octave chains sharing loads, a staircase where the
// longest tau of a chain runs out, thread splits) against the one-tau-at-a-time sums.
class MultiTauPasses : public ::testing::TestWithParam<size_t> {};

TEST_P(MultiTauPasses, EqualOneTauAtATime) {
  const size_t n = GetParam();
  auto y = White(n, 0.01, 11);
  for (size_t i = 0; i < n; ++i) y[i] += 2e-6 * double(i) + 40.0;  // drift and an offset
  auto gappy = y;
  for (size_t i = n / 7; i < n; i += 997) gappy[i] = std::nan("");
  const std::vector<std::vector<int64_t>> grids = {
      {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384},  // octave
      {1, 2, 3, 6, 12, 24, 48, 100, 200, 400, 800, 1600, 3200, 6400, 17000},   // broken chains
      {5, 10, 20, 40},                                                         // short chain
      {4, 16, 64, 1024, 2048},  // powers of two with levels between them skipped
      {8000, 16000}};
  for (const auto* values : {&y, &gappy}) {
    for (DataType t : {DataType::kFrequency, DataType::kPhase}) {
      PhaseData data(*values, t, kTau0);
      for (Estimator e :
           {Estimator::kOadev, Estimator::kOhdev, Estimator::kMdev, Estimator::kTotdev}) {
        for (const auto& grid : grids) {
          for (int threads : {1, 2, 3}) {
            auto all = EstimateVariances(data, e, grid, threads);
            ASSERT_EQ(all.size(), grid.size());
            for (size_t k = 0; k < grid.size(); ++k) {
              const VarianceEstimate one = EstimateVariance(data, e, grid[k]);
              SCOPED_TRACE(std::string(EstimatorName(e)) + " m=" + std::to_string(grid[k]) +
                           " threads=" + std::to_string(threads) +
                           (values == &gappy ? " gaps" : ""));
              EXPECT_EQ(all[k].terms, one.terms);
              if (one.terms == 0) continue;
              ASSERT_GT(one.variance, 0);
              EXPECT_NEAR(all[k].variance / one.variance, 1.0, 1e-9);
            }
          }
        }
      }
    }
  }
}

// 70001: odd, and long enough for two threads to split the blocks and for several chunks of
// the window sums; 3001 and 100: one short block, factors longer than the data.
INSTANTIATE_TEST_SUITE_P(Lengths, MultiTauPasses, ::testing::Values(70001, 3001, 100));

TEST(Properties, TenPercentGapsStayInsideGapFreeBounds) {
  // 10 % of samples occluded, in runs of 0.1-2 s as real occlusions come.
  const size_t n = 1 << 18;
  auto y = White(n, 0.02, 5);
  std::vector<double> gappy(y);
  Rng r(6);
  size_t removed = 0;
  while (removed < n / 10) {
    size_t len = 12 + size_t(r.Uniform() * 228);
    size_t start = size_t(r.Uniform() * double(n - len));
    for (size_t i = start; i < start + len; ++i) {
      if (!std::isnan(gappy[i])) ++removed;
      gappy[i] = NAN;
    }
  }
  PhaseData full(y, DataType::kFrequency, kTau0), gap(gappy, DataType::kFrequency, kTau0);
  std::vector<int64_t> m = {1, 2, 4, 8, 16, 32, 64, 128};
  for (Estimator e : {Estimator::kOadev, Estimator::kMdev, Estimator::kHdev, Estimator::kTotdev}) {
    CurveOptions opt;
    opt.fixed_alpha = 0;
    opt.confidence = 0.95;  // the gap-free estimate's 95 % bounds
    auto a = ComputeCurve(full, e, m, opt), b = ComputeCurve(gap, e, m, opt);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_LT(b[i].terms, a[i].terms) << "gap terms are dropped";
      EXPECT_GE(b[i].dev, a[i].lo) << EstimatorName(e) << " m=" << a[i].m;
      EXPECT_LE(b[i].dev, a[i].hi) << EstimatorName(e) << " m=" << a[i].m;
    }
  }
  // Phase-type input with gaps.
  PhaseData pfull(y, DataType::kPhase, kTau0), pgap(gappy, DataType::kPhase, kTau0);
  for (int64_t mm : {1, 4, 32}) {
    auto va = EstimateVariance(pfull, Estimator::kOadev, mm),
         vb = EstimateVariance(pgap, Estimator::kOadev, mm);
    EXPECT_LT(vb.terms, va.terms);
    EXPECT_NEAR(std::sqrt(vb.variance / va.variance), 1.0, 0.05) << mm;
  }
}

// Naive MATLAB-semantics Hampel for cross-checking the sliding implementation.
int64_t NaiveHampel(std::vector<double>& x, int64_t k, double nsigma, double floor) {
  const std::vector<double> orig = x;
  int64_t n = int64_t(x.size()), replaced = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (std::isnan(orig[i])) continue;
    std::vector<double> w;
    for (int64_t j = std::max<int64_t>(0, i - k); j <= std::min(n - 1, i + k); ++j) {
      if (!std::isnan(orig[j])) w.push_back(orig[j]);
    }
    if (w.size() < 3) continue;
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      size_t s = v.size();
      return s % 2 ? v[s / 2] : 0.5 * (v[s / 2 - 1] + v[s / 2]);
    };
    double m = median(w);
    std::vector<double> dev;
    for (double v : w) dev.push_back(std::abs(v - m));
    double sigma = std::max(1.482602218505602 * median(dev), floor);
    if (std::abs(orig[i] - m) > nsigma * sigma) {
      x[i] = m;
      ++replaced;
    }
  }
  return replaced;
}

TEST(Hampel, MatchesNaiveMatlabSemantics) {
  Rng r(7);
  for (int trial = 0; trial < 20; ++trial) {
    size_t n = 50 + size_t(r.Uniform() * 400);
    std::vector<double> x(n);
    for (double& v : x) {
      v = std::round(r.Normal() * 3) * 0.01;  // quantised: MAD is often 0
      if (r.Uniform() < 0.03) v += 0.5;       // outliers
      if (r.Uniform() < 0.05) v = NAN;        // gaps
    }
    std::vector<double> a(x), b(x);
    HampelOptions opt;
    opt.window_s = double(1 + trial % 7);
    opt.nsigma = trial % 2 ? 3 : 5;
    opt.sigma_floor = trial % 3 ? 0.0029 : 0.0;
    int64_t ra = HampelFilter(a, 1.0, opt);
    // Half-window k = max(3, window_s * rate), the documented rule (rate 1 Hz here).
    int64_t rb =
        NaiveHampel(b, std::max<int64_t>(3, int64_t(opt.window_s)), opt.nsigma, opt.sigma_floor);
    EXPECT_EQ(ra, rb) << "trial " << trial;
    for (size_t i = 0; i < n; ++i) {
      if (std::isnan(b[i])) {
        EXPECT_TRUE(std::isnan(a[i]));
      } else {
        EXPECT_EQ(a[i], b[i]) << "trial " << trial << " i " << i;
      }
    }
  }
}

TEST(Hampel, DefaultLeavesWhiteLevelUnbiasedPapersSettingDoesNot) {
  const double sigma = 0.02;
  auto y = White(1 << 20, sigma, 8);
  auto avar1 = [](const std::vector<double>& v) {
    PhaseData d(v, DataType::kFrequency, kTau0);
    return EstimateVariance(d, Estimator::kOadev, 1).variance;
  };
  const double clean = avar1(y);
  std::vector<double> def(y), paper(y);
  HampelOptions o;  // default 1 s, 5 sigma
  int64_t replaced_default = HampelFilter(def, 120, o);
  o.nsigma = 3;
  int64_t replaced_paper = HampelFilter(paper, 120, o);
  EXPECT_LT(std::abs(avar1(def) / clean - 1), 0.005) << replaced_default << " replaced";
  // docs/method.md §6: 3 sigma replaces ~0.34 % and biases AVAR by about -3.4 %.
  EXPECT_NEAR(double(replaced_paper) / double(y.size()), 0.0034, 0.0008);
  EXPECT_NEAR(avar1(paper) / clean - 1, -0.034, 0.01);
}

TEST(ChiSquare, KnownQuantiles) {
  EXPECT_NEAR(ChiSquareQuantile(0.975, 10), 20.4832, 1e-4);
  EXPECT_NEAR(ChiSquareQuantile(0.025, 10), 3.24697, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.5, 1), 0.454936, 1e-6);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 100), 124.342, 1e-3);
  // Large nu: normal limit nu + z sqrt(2 nu).
  double nu = 2e6;
  EXPECT_NEAR(ChiSquareQuantile(0.8415, nu), nu + 1.00042 * std::sqrt(2 * nu), 5.0);
  EXPECT_NEAR(RegularizedGammaP(3, 2), 0.3233235838, 1e-9);
}

TEST(Edf, GreenhallMatchesMethodNumbers) {
  // docs/method.md §3: N = 2^21, m = 120 -> 26 212 (white FM), 20 510 (flicker FM), 16 195 (RW).
  const int64_t n = (1 << 21) + 1;
  EXPECT_NEAR(GreenhallEdf(0, 2, 120, n, true, false), 26212, 30);
  EXPECT_NEAR(GreenhallEdf(-1, 2, 120, n, true, false), 20510, 30);
  EXPECT_NEAR(GreenhallEdf(-2, 2, 120, n, true, false), 16195, 30);
}

TEST(Welch, WhiteFloorIsH0AndALineIsFound) {
  const double sigma = 7.746e-3, rate = 120, f0 = 14.4, amp = 3.56e-3;
  auto y = White(1 << 21, sigma, 9);
  for (size_t i = 0; i < y.size(); ++i)
    y[i] += amp * std::sin(2 * M_PI * f0 * double(i) / rate + 0.3);
  auto psd = WelchPsd(y, rate);
  ASSERT_TRUE(psd.has_value());
  // Floor: h0 = 2 sigma^2 tau0 (one-sided). Median of bins 100..1000 of chi2 with many EDF.
  std::vector<double> bins(psd->density.begin() + 100, psd->density.begin() + 1000);
  std::nth_element(bins.begin(), bins.begin() + bins.size() / 2, bins.end());
  EXPECT_NEAR(bins[bins.size() / 2] / (2 * sigma * sigma / rate), 1.0, 0.03);
  ASSERT_FALSE(psd->peaks.empty());
  EXPECT_NEAR(psd->peaks[0].f_hz, f0, psd->df_hz * 0.25);
  EXPECT_NEAR(psd->peaks[0].amplitude / amp, 1.0, 0.05);
  // No false lines in pure white noise at the 1e-3 family-wise rate (fixed seed).
  auto quiet = WelchPsd(White(1 << 20, sigma, 10), rate);
  EXPECT_TRUE(quiet->peaks.empty());
}

TEST(PairStats, CorrectedFormulas) {
  // Two markers 160 mm apart along x with correlated noise of known sigma and covariance.
  Rng r(11);
  MarkerTrack a, b;
  a.label = "A";
  b.label = "B";
  const size_t n = 200000;
  for (size_t i = 0; i < n; ++i) {
    double common = r.Normal() * 0.02, e1 = r.Normal() * 0.01, e2 = r.Normal() * 0.015;
    a.x.push_back(166.5 + common + e1);
    b.x.push_back(6.0 + common + e2);
    a.y.push_back(1.0);
    b.y.push_back(1.0);
    a.z.push_back(0.0);
    b.z.push_back(0.0);
    a.flags.push_back(kSampleValid);
    b.flags.push_back(kSampleValid);
  }
  PairStats s = ComputePairStats(a, b);
  EXPECT_EQ(s.axis, 'x');
  EXPECT_NEAR(s.mu_e, 160.5, 1e-3);
  EXPECT_NEAR(s.sigma_B, std::sqrt(s.sigma1 * s.sigma1 + s.sigma2 * s.sigma2), 1e-12);
  // sigma_C = SD of the difference, which here is also sigma_L (the bar lies along x).
  EXPECT_NEAR(s.sigma_C, std::sqrt(0.01 * 0.01 + 0.015 * 0.015), 3e-4);
  EXPECT_NEAR(s.sigma_C / s.sigma_L, 1.0, 1e-6);
  EXPECT_NEAR(s.cov12, 0.02 * 0.02, 2e-5);
}

}  // namespace
}  // namespace mocapnoise
