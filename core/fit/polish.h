#pragma once
// Local refinement of the nonlinear parameters with NLopt's BOBYQA (docs/method.md §4.3); the
// amplitudes come from Problem::Evaluate at every step (variable projection).

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// BOBYQA from `start` over log T_c1, log(T_c(k+1) / T_c(k)) and log f0, with at most
// `max_eval` evaluations; each f0 stays within kF0SeedWindow of its entry in `seeds`.
StructureFit Polish(Problem& P, const Structure& st, const Theta& start, const Theta& seeds,
                    int max_eval, ProgressSink* sink);

}  // namespace mocapnoise::fit_internal
