// The fast subset of the issue-10 simulation study (bench/fit_study runs all rows): three cleaned
// 'All' rows of the paper, one per camera type, 2 seeds each at the study's 2^21 samples and
// 120 Hz, the default pipeline. Seeds 11 and 12 are not the ones bench/fit_study reports by
// default. This is a regression guard, not acceptance 1 (>= 90 % structures right, >= 90 %
// coverage, median h_0 width <= 5 % over all rows at >= 8 seeds, which `bench/fit_study --seeds 8
// --check` tests and the fit does not meet yet): at least 4 of the 6 structures right, at least
// 85 % of the visible coefficients inside their 95 % interval, median relative h_0 width <= 5 %.
// Measured on this subset: 5/6 right, 40/40 inside. Before the dropped random walk and flicker
// were carried in the intervals (docs/method.md §4.6) the whole study's coverage at 2 seeds was
// 79.4 %.

#include <gtest/gtest.h>

#include <cstdio>

#include "study/fit_study.h"

namespace mocapnoise::study {
namespace {

TEST(FitStudy, FastSubsetRegressionGuard) {
  StudyOptions o;
  o.seeds = 2;
  o.first_seed = 11;
  std::vector<CleanedRow> rows;
  for (const PaperRow& p : PaperAllRows()) {
    if (p.name != "A1b T40 y1 All" && p.name != "A2e Bonita y2 All" &&
        p.name != "A3d Vantage x2 All")
      continue;
    CleanedRow c = CleanRow(p, o.samples, o.rate_hz);
    ASSERT_TRUE(c.valid) << c.name << ": " << c.reason;
    rows.push_back(c);
  }
  ASSERT_EQ(rows.size(), 3u);
  const std::vector<RecordingScore> scores = RunStudy(rows, o);
  for (const RecordingScore& r : scores) {
    std::printf("%s seed %llu: K=%d J=%d (visible %d+%d / %d+%d) %s inside %d/%d %s\n",
                r.row.c_str(), static_cast<unsigned long long>(r.seed), r.fit_gm, r.fit_sin,
                r.visible_gm, r.marginal_gm, r.visible_sin, r.marginal_sin,
                r.structure_right ? "right" : "WRONG", r.inside, r.coefficients, r.misses.c_str());
  }
  const StudySummary s = Summarise(scores);
  EXPECT_GE(s.structure_right, 4);
  EXPECT_GE(s.coverage(), 0.85);
  EXPECT_GE(s.median_h0_width, 0.0);
  EXPECT_LE(s.median_h0_width, 0.05);
  EXPECT_GE(s.coefficients, 6 * 4);
}

}  // namespace
}  // namespace mocapnoise::study
