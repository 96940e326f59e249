#pragma once
// Every parameter of a structure in one log10 vector, for the solvers that search amplitudes
// and nonlinear parameters together (SA + ACO_R, LM) instead of projecting the amplitudes out.

#include <vector>

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// Box bounds, log10 of: power laws (5), [drift^2], q_c^2 x K, T_c x K, A^2 x J, f0 x J.
struct FullParams {
  std::vector<double> lo, hi;
};

FullParams FullBounds(const Problem& P, const Structure& st, const Theta& seeds, bool drift);

// x (log10, in FullParams order) -> nonlinear parameters and amplitudes (Problem column order).
void SplitFull(const std::vector<double>& x, const Structure& st, bool drift, Theta* th,
               std::vector<double>* c);

// The model AVAR at the fit's taus for x, counted as one evaluation.
std::vector<double> FullModel(Problem& P, const Structure& st, bool drift,
                              const std::vector<double>& x);

// A StructureFit at x (termination left to the caller).
StructureFit FullFit(Problem& P, const Structure& st, bool drift, const std::vector<double>& x);

}  // namespace mocapnoise::fit_internal
