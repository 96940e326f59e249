#pragma once
// Joint refinement of amplitudes and nonlinear parameters on the GLS objective (docs/method.md
// §4.3). Variable projection takes the amplitudes from the IRLS-NNLS of Problem::Evaluate, whose
// fixed point solves the reweighted, linearised problem: with GLS weights it is not the minimiser
// of Q = |L^-1 d|^2 itself (the Gamma deviance residuals d are not linear in the amplitudes and
// the whitening mixes their weights), and on the long-tau points (EDF of a few) the gap is
// several units of Q. This step minimises Q over all parameters from the varpro solution.

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// BOBYQA from `f` over the log of every nonzero amplitude (zero ones stay zero), log T_c1,
// log(T_c(k+1) / T_c(k)) and log f0 (each f0 within kF0SeedWindow of its entry in `seeds`);
// replaces f's parameters and evaluation when Q is lower. Nothing for weights other than kGls,
// unless `deviance_too`: then a kEdf problem (no whitening, Q = the deviance) is refined the
// same way (the GLS pilot fit, fit.cc).
void RefineJointly(Problem& P, const Theta& seeds, ProgressSink* sink, StructureFit* f,
                   bool deviance_too = false);

}  // namespace mocapnoise::fit_internal
