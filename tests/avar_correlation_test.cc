// The model correlation of AVAR estimates across tau (core/fit/avar_correlation.h) against Monte
// Carlo: the sample correlation of octave OADEV^2 estimates over many simulated records.

#include "fit/avar_correlation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

constexpr double kTau0 = 1.0 / 120;
constexpr int64_t kSamples = 1 << 14;
constexpr int kRecords = 400;

// Sample correlation matrix of the AVAR estimates at octave factors `m` over kRecords records.
std::vector<double> MonteCarloCorrelation(const NoiseModel& model, const std::vector<int64_t>& m) {
  const size_t n = m.size();
  std::vector<double> sum(n, 0), sum2(n * n, 0);
  for (int r = 0; r < kRecords; ++r) {
    const auto y = SimulateSeries(model, kSamples, kTau0, 77 + uint64_t(r));
    const PhaseData data(y, DataType::kFrequency, kTau0, 1);
    CurveOptions co;
    co.threads = 1;
    const auto curve = ComputeCurve(data, Estimator::kOadev, m, co);
    for (size_t i = 0; i < n; ++i) {
      const double a = curve[i].dev * curve[i].dev;
      sum[i] += a;
      for (size_t j = 0; j < n; ++j) sum2[i * n + j] += a * curve[j].dev * curve[j].dev;
    }
  }
  std::vector<double> c(n * n);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      auto cov = [&](size_t a, size_t b) {
        return sum2[a * n + b] / kRecords - sum[a] * sum[b] / (double(kRecords) * kRecords);
      };
      c[i * n + j] = cov(i, j) / std::sqrt(cov(i, i) * cov(j, j));
    }
  }
  return c;
}

void ExpectMatches(const NoiseModel& model) {
  const std::vector<int64_t> m = {2, 4, 8, 16, 32};
  std::vector<double> tau;
  for (int64_t k : m) tau.push_back(double(k) * kTau0);
  const std::vector<double> model_r = fit_internal::AvarCorrelation(model, tau, kTau0);
  const std::vector<double> mc = MonteCarloCorrelation(model, m);
  const size_t n = m.size();
  for (size_t i = 0; i + 1 < n; ++i) {
    for (size_t j = i + 1; j < n && j <= i + 2; ++j) {
      // The sample correlation of 400 records has a standard error below 0.05.
      EXPECT_NEAR(model_r[i * n + j], mc[i * n + j], 0.12) << "m " << m[i] << " vs " << m[j];
    }
  }
}

TEST(AvarCorrelation, WhiteNoiseMatchesMonteCarlo) {
  NoiseModel white;
  white.h_0 = 1e-6;
  ExpectMatches(white);
}

TEST(AvarCorrelation, RandomWalkMatchesMonteCarlo) {
  NoiseModel rw;
  rw.h_m2 = 1e-6;
  ExpectMatches(rw);
}

TEST(AvarCorrelation, GaussMarkovMatchesMonteCarlo) {
  NoiseModel gm;
  gm.h_0 = 1e-7;
  gm.gauss_markov = {{1e-2, 0.1}};
  ExpectMatches(gm);
}

TEST(AvarCorrelation, CholeskyReproducesTheMatrix) {
  const std::vector<double> a = {4, 2, 0.4, 2, 3, 0.5, 0.4, 0.5, 2};
  const std::vector<double> l = fit_internal::CholeskyLower(a, 3);
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = 0; j < 3; ++j) {
      double s = 0;
      for (size_t k = 0; k < 3; ++k) s += l[i * 3 + k] * l[j * 3 + k];
      EXPECT_NEAR(s, a[i * 3 + j], 1e-12);
    }
  }
}

}  // namespace
}  // namespace mocapnoise
