#pragma once
// Model order (docs/method.md §4.5): which structures (K Gauss-Markov terms, J sinusoids) to try,
// the sanity rules, BIC with a likelihood-ratio step-down, and dropping negligible power laws.

#include <utility>
#include <vector>

#include "fit/problem.h"

namespace mocapnoise::fit_internal {

// Detectability of column j of fit f: the largest, over the taus, of its AVAR divided by the
// standard error of the AVAR estimate there, M sqrt(2 / nu).
double TermDetectability(Problem& P, const StructureFit& f, size_t j);

// BIC = deviance + p ln(n_tau).
double Bic(double deviance, int parameters, int n_tau);

// The most GM terms the tau range allows (o.max_gm, or 0 when tc_hi < kMinTcRatio tc_lo);
// throws SpecError when o.gm forces terms the range cannot hold.
int MaxGm(const Problem& P, const FitOptions& o);

// The highest sinusoid frequency a seed may have: Nyquist, or lower where the sinusoid's AVAR
// bump would peak below tau0.
double MaxSeedHz(const Problem& P, double tau0_s);

// o.f0_seeds_hz inside [f_lo, MaxSeedHz], in their order.
Theta UsableSeeds(const Problem& P, const FitOptions& o, double tau0_s);

// The forced structure (o.gm / o.sin), or every K <= max_gm, J <= o.max_sin with enough seeds
// and enough taus for its parameters. Throws SpecError for a forced structure that
// lacks seeds or taus.
std::vector<Structure> CandidateStructures(const Problem& P, const FitOptions& o, int max_gm,
                                           const Theta& seeds, double tau0_s);

// Fits `st` with o.method from the first st.sin `seeds`, every power law in.
StructureFit FitStructure(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                          ProgressSink* sink);

struct Selection {
  StructureFit best;
  bool cancelled = false;
  bool found = false;     // some sane structure has a finite BIC
  double best_score = 0;  // the ranking score of `best`
  // Every sane structure fitted, with its ranking score (for the structure-averaged intervals
  // of model_average.h).
  std::vector<std::pair<double, StructureFit>> sane;
};

// Fits every structure (with varpro when there are several), keeps the sane one of least BIC,
// then steps down while an extra GM term fails the likelihood-ratio check; with GLS weights
// keeps the sane one of least GLS objective + per-term penalty (no step-down). Appends every
// structure tried to `candidates`.
Selection SelectStructure(Problem& P, const std::vector<Structure>& structures, const Theta& seeds,
                          const FitOptions& o, ProgressSink* sink,
                          std::vector<FitResult::Candidate>* candidates);

}  // namespace mocapnoise::fit_internal
