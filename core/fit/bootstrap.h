#pragma once
// Parametric bootstrap of the fitted curve for 95 % intervals (FitOptions::bootstrap).

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// Redraws the curve o.bootstrap times from `best`'s model, refits best.structure from its
// correlation times and fills result->has_ci and the ci_* intervals (left unset when fewer
// than 10 replicates give a finite fit). Leaves P's target as it found it and its excluded
// columns at best.excluded.
void AddBootstrapIntervals(Problem& P, const StructureFit& best, const FitData& data,
                           const FitOptions& o, ProgressSink* sink, FitResult* result);

}  // namespace mocapnoise::fit_internal
