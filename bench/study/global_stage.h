#pragma once
// Issue 10, acceptance 2: the default solver's objective against the lowest that sa-aco reaches
// with several seeds, on one synthetic recording of a cleaned paper row with a forced structure
// (the same GLS objective). Used by bench/fit_global and tests/global_stage_test.

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "study/fit_study.h"

namespace mocapnoise::study {

// The default may exceed the lowest objective of any solver by this factor at most.
constexpr double kAllowedObjectiveRatio = 1.001;
constexpr int kSaAcoSeeds = 5;
// Every fit drops a power-law term whose removal raises its objective by less than this (a
// chi^2_1 99 % step, docs/method.md §4.5): a default fit with fewer terms than sa-aco's may
// be above it by this much a term and still have missed no minimum of its own structure.
// (Vantage z1 seed 2: the default dropped h_2 for 0.15, sa-aco kept it.)
constexpr double kDropPenalty = 6.63;

struct GlobalCase {
  const CleanedRow* row = nullptr;
  uint64_t seed = 0;
  int gm = 0, sin = 0;
  double def_objective = 0, def_deviance = 0, def_seconds = 0;
  double best_saaco = 0, best_saaco_deviance = 0, saaco_seconds = 0;
  int def_parameters = 0, saaco_parameters = 0;  // FitSummary::parameters
  std::string note, def_tc, saaco_tc;            // an error; the fitted correlation times
  // default / lowest sa-aco objective, less kDropPenalty for each term the default has fewer;
  // > kAllowedObjectiveRatio, or a note, fails.
  double ratio() const {
    const int fewer = std::max(0, saaco_parameters - def_parameters);
    return (def_objective - kDropPenalty * fewer) / best_saaco;
  }
  bool ok() const { return note.empty() && ratio() <= kAllowedObjectiveRatio; }
};

// Simulates c.row at c.seed (SimulateCurve), fits --gm c.gm --sin c.sin with the default solver
// and with sa-aco seeds 1..kSaAcoSeeds, fills the figures.
void RunGlobalCase(GlobalCase& c, const StudyOptions& o);

// Every case, o.threads at a time; a dot on stderr as each ends.
void RunGlobalCases(std::vector<GlobalCase>& cases, const StudyOptions& o);

}  // namespace mocapnoise::study
