#pragma once
// Intervals that carry the structure's uncertainty (docs/method.md §4.6): the chosen structure's
// asymptotic intervals widened by the other sane structures in proportion to their Akaike
// weights (Buckland, Burnham & Augustin, Biometrics 53, 1997; Burnham & Anderson, Model
// Selection and Multimodel Inference, 2002, §4.3.2 "unconditional variance").

#include <utility>
#include <vector>

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// `result` holds the asymptotic intervals of `best`; `sane` every sane structure's fit with its
// ranking score (an AIC-type score: the GLS objective plus 2 per parameter). For each log
// parameter phi of `best` with standard error sigma, the structures k that have the same term
// (power law by column, GM term by nearest T_c within a factor kMatchRatio, sinusoid by
// nearest f0) give sigma_u = sum_k w_k sqrt(sigma_k^2 + (phi_k - phi)^2), w_k proportional to
// exp(-(score_k - score_best) / 2) over those k (best included); the interval becomes
// exp(phi +- 1.96 sigma_u) where that is wider. An amplitude at zero in `best` keeps its
// [0, hi] interval, hi raised to the weighted upper bound of the structures where it is not zero.
// A structure with a GM term or sinusoid of detectability below 5 is left out: it is a nested
// structure plus a term the record barely shows, whose optimum moves with round-off.
void AddStructureUncertainty(Problem& P, const StructureFit& best,
                             const std::vector<std::pair<double, StructureFit>>& sane, bool drift,
                             FitResult* result);

}  // namespace mocapnoise::fit_internal
