#pragma once
// 95 % intervals from the asymptotic covariance of the GLS estimate (docs/method.md §4.6): the
// inverse of J^T J, J the Jacobian of the whitened residuals L^-1 D^-1 (s - M) with respect to the
// log parameters (log amplitude per nonzero column, log T_c, log f0), D = M sqrt(2 / nu).

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// Fills result->has_ci and the ci_* intervals for `best` (with `drift` as in the options):
// exp(+-1.96 sigma) around each estimate in log space. A random walk or flicker amplitude at zero
// (dropped, or set to zero by NNLS) stays free as a linear amplitude in the covariance and gets
// [0, 1.96 sigma]; other zero amplitudes get [0, 0].
// Leaves them unset when the information matrix is not finite.
void AddAsymptoticIntervals(Problem& P, const StructureFit& best, bool drift, FitResult* result);

// Per-term detectability of `best` (FitResult::detectability order).
std::vector<double> Detectabilities(Problem& P, const StructureFit& best, bool drift);

}  // namespace mocapnoise::fit_internal
