// The fast subset of bench/fit_global (issue 10, acceptance 2): on the Vantage z1 'All' row
// (three GM terms, the "Vantage-like --gm 3 --sin 0" case where varpro's global stage missed,
// 5.09 against sa-aco's 4.60) and the Bonita y1 row (three GM terms; before the joint refinement
// of docs/method.md §4.3 the default reached 7.36 against sa-aco's 3.97 at seed 1), the default
// solver's GLS objective is within 0.1 % of the lowest that sa-aco reaches with 5 seeds on the
// same curve and forced structure (less kDropPenalty a power law the default dropped and sa-aco
// kept). Seeds 1-3, which bench/fit_global also runs by default.

#include "study/global_stage.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace mocapnoise::study {
namespace {

TEST(GlobalStage, DefaultWithinATenthPercentOfSaAcoOnThreeGmRows) {
  StudyOptions o;
  std::vector<CleanedRow> rows;
  for (const PaperRow& p : PaperAllRows()) {
    if (p.name != "A3c Vantage z1 All" && p.name != "A2b Bonita y1 All") continue;
    CleanedRow c = CleanRow(p, o.samples, o.rate_hz);
    ASSERT_TRUE(c.valid) << c.name << ": " << c.reason;
    ASSERT_EQ(c.model.gauss_markov.size(), 3u) << c.name;
    rows.push_back(c);
  }
  ASSERT_EQ(rows.size(), 2u);
  std::vector<GlobalCase> cases;
  for (const CleanedRow& r : rows) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      GlobalCase c;
      c.row = &r;
      c.seed = seed;
      c.gm = 3;
      c.sin = 0;
      cases.push_back(c);
    }
  }
  RunGlobalCases(cases, o);
  for (const GlobalCase& c : cases) {
    std::printf(
        "%s seed %llu: default %.6g (%d parameters), sa-aco best %.6g (%d), ratio %.5f "
        "(T_c%s / %s)\n",
        c.row->name.c_str(), static_cast<unsigned long long>(c.seed), c.def_objective,
        c.def_parameters, c.best_saaco, c.saaco_parameters, c.ratio(), c.def_tc.c_str(),
        c.saaco_tc.c_str());
    EXPECT_TRUE(c.note.empty()) << c.note;
    EXPECT_LE(c.ratio(), kAllowedObjectiveRatio) << c.row->name << " seed " << c.seed;
  }
}

}  // namespace
}  // namespace mocapnoise::study
