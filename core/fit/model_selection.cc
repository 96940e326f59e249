// Model-order selection (docs/method.md §4.5): structure enumeration, the sanity rules, BIC and the
// likelihood-ratio step-down, and dropping negligible power-law terms.

#include "fit/model_selection.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "fit/refine.h"
#include "fit/solvers.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/stability.h"

namespace mocapnoise::fit_internal {

namespace {

// Likelihood-ratio level each extra GM term must pass (see StepDown).
constexpr double kExtraTermLevel = 0.999;
// A T_c within 1 % (in log) of tc_lo or tc_hi is pinned at the bound: the term is not resolved.
constexpr double kPinnedLogDistance = 0.01;
// The sinusoid AVAR peaks near tau = 0.371 / f0; a seed above 0.371 / tau0 (44.5 Hz at 120 Hz)
// puts its bump below tau0, where no point can see it.
constexpr double kSinusoidPeakTauF0 = 0.371;

// GLS selection (docs/method.md §4.5): the penalty on the GLS objective per GM term and per
// sinusoid, 2 per parameter (Akaike). A Davies-type bound for an absent GM term (the maximum of
// ~8 half-chi-square(1) over the resolvable T_c, 99.9 % point 13.4) missed every long-T_c term
// that a random walk can half mimic in bench/fit_study, while no recording there gained a term
// the truth lacks at 4; the sanity rules (detectability >= 2, T_c not pinned) stay.
constexpr double kGmPenalty = 4.0;
constexpr double kSinPenalty = 4.0;
// A GLS-fitted sinusoid below kMinTermDetectability, or GM term below kMinGmDetectability, is not
// kept: a GM term has a free T_c to chase a long-tau fluctuation with (in bench/fit_study every
// invented GM term had detectability 3.9-4.2, every visible one found had > 10), a sinusoid's
// f0 is pinned by its PSD line.
constexpr double kMinTermDetectability = 2.0;
constexpr double kMinGmDetectability = 5.0;
// A power law must lower the GLS objective by the 99 % point of chi-square(1).
constexpr double kPowerLawPenalty = 6.63;

// Largest share of the model AVAR that column j carries over the taus.
double MaxShare(Problem& P, const StructureFit& f, size_t j) {
  const auto& cols = P.Columns(f.theta);
  double share = 0;
  for (int i = 0; i < P.n(); ++i) {
    const double m = f.eval.model[size_t(i)];
    if (m > 0) share = std::max(share, f.eval.c[j] * cols[j][size_t(i)] / m);
  }
  return share;
}

// docs/method.md §4.5: every GM / sinusoid term carries >= min_share somewhere and its T_c is not
// pinned at a bound.
// With GLS weights the share rule is replaced by detectability (kMinGmDetectability,
// kMinTermDetectability).
bool Sane(Problem& P, const StructureFit& f, double min_share, double min_share_line) {
  if (!f.eval.model.size() || !std::isfinite(f.eval.objective)) return false;
  const size_t first = size_t(P.fixed_columns());
  const bool gls = P.weights() == FitWeights::kGls;
  for (int k = 0; k < f.structure.gm + f.structure.sin; ++k) {
    const size_t j = first + size_t(k);
    const double need =
        k < f.structure.gm ? min_share : min_share_line;  // sinusoids come from PSD lines
    if (!(f.eval.c[j] > 0)) return false;
    const double need_d = k < f.structure.gm ? kMinGmDetectability : kMinTermDetectability;
    if (gls ? TermDetectability(P, f, j) < need_d : MaxShare(P, f, j) < need) return false;
  }
  for (double tc : f.theta.tc_s) {
    if (std::abs(std::log(tc / P.tc_lo())) < kPinnedLogDistance ||
        std::abs(std::log(tc / P.tc_hi())) < kPinnedLogDistance)
      return false;
  }
  return true;
}

// GLS: a power law stays only where leaving it out raises the GLS objective by at least
// kPowerLawPenalty (a likelihood-ratio step for one amplitude); tried from the least detectable
// up, each drop re-evaluated, so a term is never dropped that the others cannot stand in for.
// The trials compare IRLS evaluations with each other (a joint refinement per trial would cost
// one per power law); what is kept is refined jointly once more (refine.h).
void DropPowerLawsByObjective(Problem& P, StructureFit& f, const Theta& seeds) {
  // Every column, those NNLS holds at zero too (detectability 0, tried first): whether a
  // negligible term sits at zero or at 1e-12 is a matter of round-off, and a zero column left
  // in could come back once another term is dropped (a translated rigid body's rx then kept a
  // blue term that the original dropped).
  std::vector<std::pair<double, size_t>> order;
  for (size_t j = 0; j < size_t(P.fixed_columns()); ++j) {
    order.emplace_back(f.eval.c[j] > 0 ? TermDetectability(P, f, j) : 0.0, j);
  }
  std::sort(order.begin(), order.end());
  Evaluation base = P.Evaluate(f.theta);
  bool dropped = false;
  for (const auto& [d, j] : order) {
    P.excluded()[j] = true;
    Evaluation e = P.Evaluate(f.theta);
    if (std::isfinite(e.objective) && e.objective < base.objective + kPowerLawPenalty) {
      base = std::move(e);
      dropped = true;
    } else {
      P.excluded()[j] = false;
    }
  }
  f.excluded = P.excluded();
  if (dropped) {
    f.eval = std::move(base);
    RefineJointly(P, seeds, nullptr, &f);
    // Without the dropped terms the correlation times may belong in another basin: the
    // global stage again, on the reduced columns, and the lower of the two.
    if (f.structure.gm > 0) {
      Theta st_seeds;
      st_seeds.f0_hz = f.theta.f0_hz;
      FitOptions o;
      StructureFit again = VarproFit(P, f.structure, st_seeds, o, nullptr);
      again.excluded = P.excluded();
      if (std::isfinite(again.eval.objective) && again.eval.objective < f.eval.objective) {
        f = std::move(again);
      }
    }
  }
}

// Drops power-law terms that never reach min_share (SigmaTheta's rule) and re-evaluates, so
// negligible terms come out as exact zeros rather than 1e-157.
void DropNegligiblePowerLaws(Problem& P, StructureFit& f, double min_share, const Theta& seeds) {
  if (!std::isfinite(f.eval.objective)) return;
  P.excluded().assign(size_t(P.fixed_columns()), false);
  if (P.weights() == FitWeights::kGls) {
    DropPowerLawsByObjective(P, f, seeds);
    return;
  }
  bool any = false;
  for (int j = 0; j < P.fixed_columns(); ++j) {
    if (f.eval.c[size_t(j)] > 0 && MaxShare(P, f, size_t(j)) < min_share) {
      P.excluded()[size_t(j)] = true;
      any = true;
    }
  }
  if (any) {
    Evaluation e = P.Evaluate(f.theta);
    if (std::isfinite(e.objective)) f.eval = e;
  }
  f.excluded = P.excluded();
}

// BIC treats the octave points as independent; at the longest taus they are not, and BIC
// alone takes their fluctuations for extra terms (measured: 5 of 16 spurious third GM terms
// on the T40 rows). So each extra term must also pass a 99.9 % likelihood-ratio check
// (deviance drop >= chi2_dof(0.999), 13.8 for 2 dof) against the sane structure with one GM
// term less.
void StepDown(const std::vector<StructureFit>& fits, StructureFit* best) {
  for (bool stepped = true; stepped;) {
    stepped = false;
    for (const StructureFit& smaller : fits) {
      // Sinusoids are exempt: their PSD line already confirms them.
      const bool one_less = smaller.structure.gm == best->structure.gm - 1 &&
                            smaller.structure.sin == best->structure.sin;
      // Degrees of freedom: the difference in counted parameters (power-law amplitudes that
      // NNLS sets to zero do not count), so a smaller structure that spends flicker or blue
      // amplitudes to mimic the bump is not favoured for free.
      const int dof = CountParameters(*best) - CountParameters(smaller);
      if (one_less && dof >= 1 &&
          smaller.eval.deviance - best->eval.deviance < ChiSquareQuantile(kExtraTermLevel, dof)) {
        *best = smaller;
        stepped = true;
        break;
      }
    }
  }
}

// The score structures are ranked by: BIC on the deviance, or with GLS weights the GLS
// objective plus the per-term penalties.
// With a low-frequency periodogram the GLS score adds its Whittle deviance under the fitted
// model (docs/method.md §4.5): below 1 / (2 pi T_c) a Gauss-Markov term's PSD is flat while a
// random walk's keeps rising as f^-2, which the AVAR up to N/4 barely shows.
double Score(const Problem& P, const StructureFit& f) {
  if (P.weights() != FitWeights::kGls) return Bic(f.eval.deviance, CountParameters(f), P.n());
  double score = f.eval.objective + kGmPenalty * f.structure.gm + kSinPenalty * f.structure.sin;
  if (P.low_frequency().usable()) score += P.low_frequency().Deviance(ToModel(f, false));
  return score;
}

}  // namespace

double TermDetectability(Problem& P, const StructureFit& f, size_t j) {
  const auto& cols = P.Columns(f.theta);
  double d = 0;
  for (int i = 0; i < P.n(); ++i) {
    const double m = f.eval.model[size_t(i)];
    const double se = m * std::sqrt(2 / P.edf()[size_t(i)]);  // Var(s) = 2 M^2 / nu (§3)
    if (se > 0) d = std::max(d, f.eval.c[j] * cols[j][size_t(i)] / se);
  }
  return d;
}

double Bic(double deviance, int parameters, int n_tau) {
  return deviance + parameters * std::log(double(n_tau));
}

int MaxGm(const Problem& P, const FitOptions& o) {
  if (P.tc_hi() > P.tc_lo() * kMinTcRatio) return o.max_gm;
  if (o.gm.value_or(0) > 0) {
    throw SpecError("fit: the tau range is too short for Gauss-Markov terms; use --gm 0");
  }
  return 0;
}

double MaxSeedHz(const Problem& P, double tau0_s) {
  return std::min(P.f_hi(), kSinusoidPeakTauF0 / tau0_s);
}

Theta UsableSeeds(const Problem& P, const FitOptions& o, double tau0_s) {
  Theta seeds;
  for (double f : o.f0_seeds_hz) {
    if (f >= P.f_lo() && f <= MaxSeedHz(P, tau0_s)) seeds.f0_hz.push_back(f);
  }
  return seeds;
}

std::vector<Structure> CandidateStructures(const Problem& P, const FitOptions& o, int max_gm,
                                           const Theta& seeds, double tau0_s) {
  const int n = P.n();
  std::vector<Structure> structures;
  const int max_sin = std::min<int>(o.max_sin, int(seeds.f0_hz.size()));
  if (o.gm || o.sin) {
    const int J = o.sin.value_or(0);
    if (J > int(seeds.f0_hz.size())) {
      throw SpecError("fit: --sin " + std::to_string(J) + " needs " + std::to_string(J) +
                      " sinusoid frequency seed(s) inside (2/T, " +
                      std::to_string(MaxSeedHz(P, tau0_s)) + " Hz); " +
                      std::to_string(seeds.f0_hz.size()) + " available (PSD lines)");
    }
    structures.push_back({o.gm.value_or(0), J});
  } else {
    for (int J = 0; J <= max_sin; ++J) {
      for (int K = 0; K <= max_gm; ++K) structures.push_back({K, J});
    }
  }
  // A structure needs at least as many taus as parameters (amplitudes + T_c + f0).
  auto parameters = [&](const Structure& st) {
    return kPowerLaws + (o.drift ? 1 : 0) + 2 * st.gm + 2 * st.sin;
  };
  if (o.gm || o.sin) {
    if (parameters(structures[0]) > n) {
      throw SpecError("fit: " + std::to_string(parameters(structures[0])) +
                      " parameters but only " + std::to_string(n) + " taus");
    }
  } else {
    std::erase_if(structures, [&](const Structure& st) { return parameters(st) > n; });
  }
  return structures;
}

StructureFit FitStructure(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                          ProgressSink* sink) {
  Theta st_seeds;
  st_seeds.f0_hz.assign(seeds.f0_hz.begin(), seeds.f0_hz.begin() + st.sin);
  P.excluded().clear();
  switch (o.method) {
    case FitMethod::kSaAco:
      return SaAcoFit(P, st, st_seeds, o, sink);
    case FitMethod::kLm:
      return LmFit(P, st, st_seeds, o);
    default:
      return VarproFit(P, st, st_seeds, o, sink);
  }
}

Selection SelectStructure(Problem& P, const std::vector<Structure>& structures, const Theta& seeds,
                          const FitOptions& o, ProgressSink* sink,
                          std::vector<FitResult::Candidate>* candidates) {
  Selection out;
  std::vector<StructureFit> fits;  // the sane candidates
  double best_bic = HUGE_VAL;
  // Model order is chosen with varpro (fast); sa-aco and lm then fit the chosen structure.
  FitOptions select = o;
  if (structures.size() > 1) select.method = FitMethod::kVarpro;
  for (size_t s = 0; s < structures.size(); ++s) {
    const Structure& st = structures[s];
    StructureFit f = FitStructure(P, st, seeds, select, sink);
    if (f.termination == FitTermination::kCancelled) {
      out.cancelled = true;
      break;
    }
    DropNegligiblePowerLaws(P, f, o.min_share, seeds);
    const double bic = Score(P, f);  // what the structures are ranked by
    const bool sane = structures.size() == 1 || (Sane(P, f, o.min_share, o.min_share_psd_line) &&
                                                 f.termination != FitTermination::kFailed);
    candidates->push_back(
        {st.gm, st.sin, Bic(f.eval.deviance, CountParameters(f), P.n()), bic, sane});
    if (sane) {
      fits.push_back(f);
      out.sane.emplace_back(bic, f);
    }
    if (sane && bic < best_bic) {
      best_bic = bic;
      out.best = f;
    }
    if (sink) sink->Progress(double(s + 1) / double(structures.size()), "fit");
  }
  if (!out.cancelled && structures.size() > 1 && o.weights != FitWeights::kGls)
    StepDown(fits, &out.best);
  out.found = std::isfinite(best_bic);
  out.best_score = best_bic;
  return out;
}

}  // namespace mocapnoise::fit_internal
