// Structure-averaged intervals (core/fit/model_average.h) against their closed form: on a
// simulated random walk + long-T_c Gauss-Markov record (the pair a random walk half mimics),
// the one- and two-GM-term fits are combined with Akaike weights, and each widened interval is
// checked against the unconditional standard error of Buckland et al. (1997) computed here
// from the two fits' own asymptotic intervals.

#include "fit/model_average.h"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "fit/asymptotic.h"
#include "fit/model_selection.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

using namespace fit_internal;

constexpr double kTau0 = 1.0 / 120;
constexpr int64_t kSamples = int64_t{1} << 20;
constexpr double kZ95 = 1.959963984540054;

FitData Curve(uint64_t seed) {
  NoiseModel m;  // Bonita-like: white, random walk, a short and a long (584 s) GM term
  m.h_m2 = 1.5e-7;
  m.h_0 = 1.08e-4;
  m.gauss_markov = {{2.03e-1, 4.23e-2}, {5.23e-3, 5.84e2}};
  const auto y = SimulateSeries(m, kSamples, kTau0, seed);
  const PhaseData data(y, DataType::kFrequency, kTau0, 1);
  std::vector<int64_t> factors;
  for (int64_t k = 1; k <= data.phase_points() / 4; k *= 2) factors.push_back(k);
  CurveOptions co;
  co.threads = 1;
  return FitDataFromCurve(ComputeCurve(data, Estimator::kOadev, factors, co), kTau0,
                          data.phase_points());
}

struct Fitted {
  StructureFit fit;
  FitResult result;  // with its own asymptotic intervals
};

Fitted FitGm(Problem& P, int gm, const FitOptions& o) {
  Fitted f;
  f.fit = FitStructure(P, Structure{gm, 0}, Theta{}, o, nullptr);
  f.fit.excluded = P.excluded();
  f.result.model = ToModel(f.fit, false);
  f.result.gm = gm;
  AddAsymptoticIntervals(P, f.fit, false, &f.result);
  return f;
}

double SigmaLog(double value, const Interval& ci) { return std::log(ci.hi / value) / kZ95; }

TEST(ModelAverage, WidensByTheUnconditionalStandardErrorAndNeverNarrows) {
  int widened = 0;  // intervals strictly wider than the chosen fit's own
  for (uint64_t seed : {3u, 4u, 5u}) {
    const FitData d = Curve(seed);
    FitOptions o;
    Problem P(d, o);
    const Fitted one = FitGm(P, 1, o), two = FitGm(P, 2, o);
    ASSERT_TRUE(one.result.has_ci && two.result.has_ci) << "seed " << seed;
    // Alone, or with a rival of negligible weight, the intervals are the chosen fit's own.
    for (double delta : {-1.0, 40.0}) {
      FitResult r = two.result;
      std::vector<std::pair<double, StructureFit>> sane = {{10, two.fit}};
      if (delta >= 0) sane.emplace_back(10 + delta, one.fit);
      AddStructureUncertainty(P, two.fit, sane, false, &r);
      EXPECT_EQ(r.ci_h_0.lo, two.result.ci_h_0.lo) << "seed " << seed << " delta " << delta;
      EXPECT_EQ(r.ci_h_0.hi, two.result.ci_h_0.hi) << "seed " << seed << " delta " << delta;
    }
    // Equal scores: weights 1/2 each; h_0 and the short GM term exist in both fits.
    FitResult r = two.result;
    AddStructureUncertainty(P, two.fit, {{10, two.fit}, {10, one.fit}}, false, &r);
    auto expect_widened = [&](double chosen, const Interval& own, double other,
                              const Interval& other_ci, const Interval& got, const char* what) {
      const double dev = std::log(other / chosen);
      const double s_other = SigmaLog(other, other_ci);
      const double s_u =
          0.5 * SigmaLog(chosen, own) + 0.5 * std::sqrt(s_other * s_other + dev * dev);
      const double hi = std::max(own.hi, chosen * std::exp(kZ95 * s_u));
      const double lo = std::min(own.lo, chosen * std::exp(-kZ95 * s_u));
      EXPECT_NEAR(got.hi / hi, 1, 1e-9) << what << " seed " << seed;
      EXPECT_NEAR(got.lo / lo, 1, 1e-9) << what << " seed " << seed;
      EXPECT_LE(got.lo, own.lo) << what << " seed " << seed;
      EXPECT_GE(got.hi, own.hi) << what << " seed " << seed;
      widened += got.hi > own.hi;
    };
    expect_widened(two.result.model.h_0, two.result.ci_h_0, one.result.model.h_0, one.result.ci_h_0,
                   r.ci_h_0, "h_0");
    expect_widened(two.result.model.gauss_markov[0].qc, two.result.ci_gauss_markov[0].first,
                   one.result.model.gauss_markov[0].qc, one.result.ci_gauss_markov[0].first,
                   r.ci_gauss_markov[0].first, "GM1 q_c");
    // The long term has no counterpart in the one-term fit (its T_c is > 10x away from the
    // short one's), so its interval stays its own.
    EXPECT_EQ(r.ci_gauss_markov[1].second.hi, two.result.ci_gauss_markov[1].second.hi);
    EXPECT_GT(two.result.model.gauss_markov[1].tc_s, 10 * one.result.model.gauss_markov[0].tc_s);
  }
  // The rival's estimates differ (its random walk took the long term's share), so the
  // structure's uncertainty must show in most of the six intervals.
  EXPECT_GE(widened, 4);
}

}  // namespace
}  // namespace mocapnoise
