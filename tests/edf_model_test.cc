// The EDF behind the curves' bounds against Monte Carlo (EdfModel): the spread of OADEV and
// OHDEV estimates over many synthetic series of known noise is the truth both models are
// judged by. ν = 2 E[s²]² / Var[s²] (the chi-square's own relation, docs/method.md §3).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

constexpr int64_t kSamples = 1000;  // frequency samples per series (N = 1001 phase points)
constexpr int kSeries = 6000;       // relative standard error of a measured ν: about 2-3 %
constexpr double kTau0 = 1.0 / 120;
const int64_t kFactors[] = {1, 2, 4, 8, 16};

struct Case {
  const char* name;
  int alpha;  // S_y ~ f^alpha
  NoiseModel model;
};

std::vector<Case> Cases() {
  NoiseModel white, flicker, walk;
  white.h_0 = 1;
  flicker.h_m1 = 1;
  walk.h_m2 = 1;
  return {{"white FM", 0, white}, {"flicker FM", -1, flicker}, {"random-walk FM", -2, walk}};
}

// Measured ν at every factor, over kSeries seeds.
std::vector<double> MonteCarloEdf(const NoiseModel& model, Estimator e) {
  const size_t nf = std::size(kFactors);
  std::vector<double> sum(nf), sum_sq(nf);
  for (int s = 0; s < kSeries; ++s) {
    const PhaseData data(SimulateSeries(model, kSamples, kTau0, 1000003ull * uint64_t(s) + 17),
                         DataType::kFrequency, kTau0, 1);
    const auto v = EstimateVariances(data, e, kFactors, 1);
    for (size_t i = 0; i < nf; ++i) {
      sum[i] += v[i].variance;
      sum_sq[i] += v[i].variance * v[i].variance;
    }
  }
  std::vector<double> edf(nf);
  for (size_t i = 0; i < nf; ++i) {
    const double mean = sum[i] / kSeries;
    const double var = sum_sq[i] / kSeries - mean * mean;
    edf[i] = 2 * mean * mean / var;
  }
  return edf;
}

// Both models are continuous-time; a sampled random walk's first differences are white, so
// at m = 1-2 its ν is N-ish where both models give 10-20 % less (OADEV: wider bounds) or,
// for OHDEV at m = 1, 20 % more. Elsewhere the sampled model is within 8 % of Monte Carlo
// (10 % for flicker FM at m = 1, whose finite Kasdin-Walter series are not quite stationary).
double Tolerance(int alpha, int64_t m) {
  if (alpha == -2 && m <= 2) return 0.25;
  if (alpha == -1 && m == 1) return 0.10;
  return 0.08;
}

void ExpectSampledModelMatches(Estimator e) {
  const int64_t n_phase = kSamples + 1;
  for (const Case& c : Cases()) {
    const std::vector<double> measured = MonteCarloEdf(c.model, e);
    double worst_sampled = 0, worst_stable32 = 0;
    for (size_t i = 0; i < std::size(kFactors); ++i) {
      const int64_t m = kFactors[i];
      const double sampled = EdfFor(e, c.alpha, m, n_phase, EdfModel::kSampled);
      const double stable32 = EdfFor(e, c.alpha, m, n_phase, EdfModel::kStable32);
      std::printf("%s %s m=%lld: Monte Carlo %.0f, sampled %.0f, stable32 %.0f\n",
                  std::string(EstimatorName(e)).c_str(), c.name, static_cast<long long>(m),
                  measured[i], sampled, stable32);
      worst_sampled = std::max(worst_sampled, std::abs(std::log(sampled / measured[i])));
      worst_stable32 = std::max(worst_stable32, std::abs(std::log(stable32 / measured[i])));
      // MDEV from m = 2 keeps F = 1, a continuous average where the estimator averages m
      // samples: 9 % low at m = 2 for white noise (bounds a little wide).
      const double extra = e == Estimator::kMdev && m >= 2 ? 0.04 : 0.0;
      EXPECT_NEAR(sampled / measured[i], 1.0, Tolerance(c.alpha, m) + extra)
          << c.name << " m=" << m;
    }
    // The reason the sampled model is the default: Greenhall's averaged phase misses by more.
    if (c.alpha == 0) {
      EXPECT_GT(worst_stable32, 0.12) << c.name;
      EXPECT_LT(worst_sampled, e == Estimator::kMdev ? 0.10 : 0.06) << c.name;
    }
    // (For a random walk at m = 1-2 neither model is right; see Tolerance.)
    if (c.alpha >= -1) {
      EXPECT_LT(worst_sampled, worst_stable32) << c.name;
    }
  }
}

TEST(EdfModel, SampledMatchesMonteCarloForOadev) { ExpectSampledModelMatches(Estimator::kOadev); }

TEST(EdfModel, SampledMatchesMonteCarloForOhdev) { ExpectSampledModelMatches(Estimator::kOhdev); }

// At m = 1 MDEV and TOTDEV are OADEV (outside tester: TOTDEV's Table 7 EDF 1.5 N gave 80 %
// coverage of a 95 % bound, MDEV's F = 1 92.7 %).
TEST(EdfModel, SampledMatchesMonteCarloForMdev) { ExpectSampledModelMatches(Estimator::kMdev); }

TEST(EdfModel, SampledMatchesMonteCarloForTotdev) { ExpectSampledModelMatches(Estimator::kTotdev); }

// What the EDF is for: a nominal 95 % bound of white position noise at tau0 holds the truth
// (sigma^2 = h0 / (2 tau0), simulate.h) in 95 % of recordings, and the Stable32 model's in
// visibly fewer. 3000 series: a standard error of 0.4 %.
TEST(EdfModel, WhiteNoiseBoundsAtTau0CoverTheirNominalLevel) {
  constexpr int kRecordings = 3000;
  NoiseModel white;
  white.h_0 = 1;
  const double truth_dev = std::sqrt(white.h_0 / (2 * kTau0));
  const int64_t m[] = {1};
  int inside_sampled = 0, inside_stable32 = 0;
  for (int s = 0; s < kRecordings; ++s) {
    const PhaseData data(SimulateSeries(white, kSamples, kTau0, 7777ull * uint64_t(s) + 5),
                         DataType::kFrequency, kTau0, 1);
    for (EdfModel model : {EdfModel::kSampled, EdfModel::kStable32}) {
      CurveOptions o;
      o.confidence = 0.95;
      o.fixed_alpha = 0;
      o.edf_model = model;
      o.threads = 1;
      const DeviationPoint p = ComputeCurve(data, Estimator::kOadev, m, o).at(0);
      const bool in = truth_dev >= p.lo && truth_dev <= p.hi;
      (model == EdfModel::kSampled ? inside_sampled : inside_stable32) += in;
    }
  }
  const double sampled = double(inside_sampled) / kRecordings;
  const double stable32 = double(inside_stable32) / kRecordings;
  std::printf("95 %% bounds at tau0 hold the truth: sampled %.2f %%, stable32 %.2f %%\n",
              100 * sampled, 100 * stable32);
  EXPECT_NEAR(sampled, 0.95, 0.01);
  EXPECT_LT(stable32, 0.94);
}

// White FM at m = 1: the estimate averages N - 2 squared first differences of white samples
// (lag-1 correlation -1/2), so ν = 2(N-2)/3 up to O(1).
TEST(EdfModel, SampledWhiteFmAtTau0IsTwoThirdsOfN) {
  for (int64_t n : {101, 1001, 6001, 100001}) {
    const double want = 2.0 * double(n - 2) / 3;
    EXPECT_NEAR(EdfFor(Estimator::kOadev, 0, 1, n, EdfModel::kSampled) / want, 1.0, 0.01) << n;
    EXPECT_GT(EdfFor(Estimator::kOadev, 0, 1, n, EdfModel::kStable32) / want, 1.15) << n;
  }
}

// Beyond Greenhall & Riley's J_max the two models are the same formula; the modified
// estimators depend on the model only at m = 1, where they are OADEV.
TEST(EdfModel, ModelsAgreeWhereTheyShould) {
  const int64_t n = 100001;
  for (int alpha : {0, -1, -2}) {
    for (int64_t m : {34, 64, 1000}) {
      EXPECT_EQ(EdfFor(Estimator::kOadev, alpha, m, n, EdfModel::kSampled),
                EdfFor(Estimator::kOadev, alpha, m, n, EdfModel::kStable32))
          << alpha << " " << m;
    }
    for (int64_t m : {2, 4, 16}) {
      EXPECT_EQ(EdfFor(Estimator::kMdev, alpha, m, n, EdfModel::kSampled),
                EdfFor(Estimator::kMdev, alpha, m, n, EdfModel::kStable32));
    }
    // At m = 1 the three are one estimator.
    const double oadev = EdfFor(Estimator::kOadev, alpha, 1, n, EdfModel::kSampled);
    EXPECT_EQ(EdfFor(Estimator::kMdev, alpha, 1, n, EdfModel::kSampled), oadev);
    EXPECT_EQ(EdfFor(Estimator::kTotdev, alpha, 1, n, EdfModel::kSampled), oadev);
  }
  // Phase noise (alpha 1, 2) needs the averaging bandwidth in either model.
  for (int alpha : {1, 2}) {
    EXPECT_EQ(EdfFor(Estimator::kOadev, alpha, 2, n, EdfModel::kSampled),
              EdfFor(Estimator::kOadev, alpha, 2, n, EdfModel::kStable32));
  }
}

}  // namespace
}  // namespace mocapnoise
