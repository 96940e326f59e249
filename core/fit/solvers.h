#pragma once
// The solvers of one structure (FitMethod). Each starts from the seed frequencies, counts its
// evaluations in the Problem and honours the sink's cancellation.

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// Variable projection: a grid over the ordered T_c, then BOBYQA from the best distinct points.
StructureFit VarproFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                       ProgressSink* sink);

// The paper's multi-start simulated annealing, refined by ACO_R, over all parameters.
StructureFit SaAcoFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                      ProgressSink* sink);

// Ordinary least squares by Levenberg-Marquardt over all parameters.
StructureFit LmFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o);

}  // namespace mocapnoise::fit_internal
