// A power law the record cannot show gets a bounded 95 % interval: fitted below detectability 2
// ("not seen"), the linear [max(0, c - 1.96 sigma), c + 1.96 sigma] (docs/method.md §4.6; in log
// form its sigma of tens to hundreds gave intervals like [1e-133, 1e120], outside tester, issue
// 15); dropped by the selection (at zero), [0, hi]. Since the selection also tries the columns
// NNLS holds at zero, such terms are nearly always dropped. Over many seeds of white noise with
// weak flicker and blue terms, every such interval holds its estimate, starts at or above 0 and
// ends where the term's AVAR stays within the measured curve's reach.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {
namespace {

TEST(WeakTermIntervals, NotSeenPowerLawsGetFiniteIntervalsWithinTheCurve) {
  int weak_terms = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    NoiseModel truth;
    truth.h_0 = 2e-6;
    truth.h_m1 = 2e-12 * double(seed);  // far below the white level at every tau
    truth.h_1 = 1e-10 * double(seed % 3);
    SimulationOptions so;
    so.duration_s = 300;
    so.markers = 1;
    so.seed = seed;
    const Recording rec = SimulateRecording(truth, so);
    AnalysisSpec spec;
    spec.channels = {"M1.x", "M1.y", "M1.z"};
    spec.fit = FitOptions{};
    ProgressSink sink;
    const AnalysisResult r = Analyze(rec, spec, sink);
    for (const ChannelResult& ch : r.channels) {
      if (!ch.fit || !ch.fit->summary.usable() || !ch.fit->has_ci) continue;
      const FitResult& f = *ch.fit;
      const double values[] = {f.model.h_m2, f.model.h_m1, f.model.h_0, f.model.h_1, f.model.h_2};
      const Interval cis[] = {f.ci_h_m2, f.ci_h_m1, f.ci_h_0, f.ci_h_1, f.ci_h_2};
      const ModelGrid grid;
      double (*columns[])(double, const ModelGrid&) = {RandomWalkAvar, FlickerAvar, WhiteAvar,
                                                       BlueAvar, VioletAvar};
      double largest_avar = 0;
      for (const auto& [e, points] : ch.curves) {
        for (const DeviationPoint& p : points) largest_avar = std::max(largest_avar, p.dev * p.dev);
      }
      for (size_t j = 0; j < 5; ++j) {
        // Fitted below detectability 2, or left at zero with an upper bound (the selection
        // drops a not-seen power law; its interval still says how much it could hold).
        const bool weak_fitted = values[j] > 0 && f.detectability.at(j) < 2;
        const bool zero_bounded = values[j] == 0 && cis[j].hi > 0;
        if (!weak_fitted && !zero_bounded) continue;
        ++weak_terms;
        const Interval& ci = cis[j];
        EXPECT_GE(ci.lo, 0.0) << ch.name << " term " << j;
        EXPECT_LE(ci.lo, values[j]) << ch.name << " term " << j;
        EXPECT_GE(ci.hi, values[j]) << ch.name << " term " << j;
        ASSERT_TRUE(std::isfinite(ci.hi)) << ch.name << " term " << j;
        // At its upper bound the term stays below 100x the largest measured AVAR at every
        // fitted tau: a bound the curve itself could have shown (the log form was 1e120).
        for (double tau : ch.fit_tau_s) {
          EXPECT_LT(ci.hi * columns[j](tau, grid), 100 * largest_avar)
              << ch.name << " term " << j << " seed " << seed << " tau " << tau << " interval ["
              << ci.lo << ", " << ci.hi << "]";
        }
      }
    }
  }
  std::printf("%d power-law terms not seen (below detectability 2 or at zero) with an interval\n",
              weak_terms);
  EXPECT_GE(weak_terms, 3) << "too few weak terms to test";
}

}  // namespace
}  // namespace mocapnoise
