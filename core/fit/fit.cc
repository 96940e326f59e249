// FitNoiseModel as a sequence of steps: check the input, enumerate the structures, choose the
// model order (model_selection.cc), refit with the requested solver, bootstrap the intervals.
// The solvers: varpro.cc + polish.cc, sa_aco.cc, lm.cc; the objective: problem.cc.

#include "mocapnoise/fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "fit/asymptotic.h"
#include "fit/avar_correlation.h"
#include "fit/bootstrap.h"
#include "fit/model_average.h"
#include "fit/model_selection.h"
#include "fit/problem.h"
#include "fit/refine.h"
#include "mocapnoise/error.h"

namespace mocapnoise {

std::string_view FitMethodName(FitMethod m) {
  switch (m) {
    case FitMethod::kVarpro:
      return "varpro";
    case FitMethod::kSaAco:
      return "sa-aco";
    case FitMethod::kLm:
      return "lm";
  }
  return "?";
}

std::string_view FitTerminationName(FitTermination t) {
  switch (t) {
    case FitTermination::kConverged:
      return "converged";
    case FitTermination::kMaxEvaluations:
      return "max_evaluations";
    case FitTermination::kRoundoffLimited:
      return "roundoff_limited";
    case FitTermination::kFailed:
      return "failed";
    case FitTermination::kCancelled:
      return "cancelled";
  }
  return "?";
}

std::string_view FitWeightsName(FitWeights w) {
  switch (w) {
    case FitWeights::kGls:
      return "gls";
    case FitWeights::kEdf:
      return "edf";
    case FitWeights::kPaper:
      return "paper";
    case FitWeights::kOls:
      return "ols";
  }
  return "?";
}

namespace {
// OADEV's EDF for random-walk FM (alpha = -2) caps each point's EDF: in GM- and
// sinusoid-dominated regions the identified alpha overstates the information (docs/method.md
// §3, "the conservative choice is the RW-type value").
constexpr int kRandomWalkFmAlpha = -2;
// The largest structures FitOptions accepts: four Gauss-Markov terms, the paper's model (its
// 13 parameters are five power laws and four (q_c, T_c) pairs), and two sinusoids.
constexpr int kMaxGmTerms = 4;
constexpr int kMaxSinusoids = 2;
// Bootstrap replicates at most: each refits the curve, so the cost of a request grows with
// them; 10^5 bounds it (the default is 200).
constexpr int kMaxBootstrap = 100000;
// The smallest max_evaluations accepted: a smaller budget is taken for a mistake (no solver
// gets a search out of it).
constexpr int kMinEvaluations = 10;
// Taus a curve needs beyond one per power-law column, so a fit of all five leaves residual
// degrees of freedom (CheckInput).
constexpr int kMinExtraTaus = 2;
}  // namespace

FitData FitDataFromCurve(const std::vector<DeviationPoint>& curve, double tau0_s, int64_t samples) {
  FitData fd;
  fd.tau0_s = tau0_s;
  fd.samples = samples;
  for (const DeviationPoint& p : curve) {
    if (!(p.dev > 0) || !(p.edf > 0) || !std::isfinite(p.edf)) continue;
    const double rw = EdfFor(Estimator::kOadev, kRandomWalkFmAlpha, p.m, samples);
    fd.tau_s.push_back(p.tau_s);
    fd.avar.push_back(p.dev * p.dev);
    fd.edf.push_back(rw > 0 ? std::min(p.edf, rw) : p.edf);
  }
  return fd;
}

bool FitOptions::IsValid(std::string* error) const {
  auto bad = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  const std::string gm_range = "0.." + std::to_string(kMaxGmTerms);
  const std::string sin_range = "0.." + std::to_string(kMaxSinusoids);
  if (gm && (*gm < 0 || *gm > kMaxGmTerms))
    return bad("--gm must be " + gm_range + " (at most four Gauss-Markov terms)");
  if (sin && (*sin < 0 || *sin > kMaxSinusoids)) return bad("--sin must be " + sin_range);
  if (max_gm < 0 || max_gm > kMaxGmTerms) return bad("max_gm must be " + gm_range);
  if (max_sin < 0 || max_sin > kMaxSinusoids) return bad("max_sin must be " + sin_range);
  if (bootstrap < 0 || bootstrap > kMaxBootstrap)
    return bad("--bootstrap must be 0.." + std::to_string(kMaxBootstrap));
  if (!(min_share >= 0 && min_share < 1)) return bad("min_share must be in [0, 1)");
  if (!(min_share_psd_line >= 0 && min_share_psd_line < 1))
    return bad("min_share_psd_line must be in [0, 1)");
  if (max_evaluations < kMinEvaluations)
    return bad("max_evaluations must be >= " + std::to_string(kMinEvaluations));
  for (double f : f0_seeds_hz) {
    if (!(f > 0) || !std::isfinite(f)) return bad("sinusoid frequency seeds must be positive");
  }
  return true;
}

namespace {

using namespace fit_internal;

// Throws SpecError unless the options are valid and the curve has at least
// kPowerLaws + kMinExtraTaus increasing taus with positive, finite AVAR and EDF.
void CheckInput(const FitData& data, const FitOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError("fit: " + error);
  const size_t n = data.tau_s.size();
  if (data.avar.size() != n || data.edf.size() != n)
    throw SpecError("fit: tau, avar and edf lengths differ");
  for (size_t i = 0; i < n; ++i) {
    if (!(data.avar[i] > 0) || !std::isfinite(data.avar[i]))
      throw SpecError("fit: AVAR values must be positive and finite");
    if (!(data.edf[i] > 0) || !std::isfinite(data.edf[i]))
      throw SpecError("fit: EDF values must be positive and finite");
    if (!(data.tau_s[i] > 0) || (i && data.tau_s[i] <= data.tau_s[i - 1]))
      throw SpecError("fit: taus must increase");
  }
  if (!(data.tau0_s > 0)) throw SpecError("fit: tau0 must be positive");
  for (double v : data.lf_psd) {
    if (!(v > 0) || !std::isfinite(v))
      throw SpecError("fit: low-frequency periodogram values must be positive and finite");
  }
  if (!data.lf_psd.empty() && (data.lf_blocks < int64_t(4 * data.lf_psd.size()) ||
                               !(data.lf_block_s > 0) || !std::isfinite(data.lf_block_s))) {
    throw SpecError("fit: the low-frequency periodogram needs lf_blocks >= 4 x its " +
                    std::to_string(data.lf_psd.size()) + " ordinates and lf_block_s > 0");
  }
  const int min_points = kPowerLaws + kMinExtraTaus;
  if (int(n) < min_points) {
    throw SpecError("fit: the curve has " + std::to_string(n) + " taus; the fit needs at least " +
                    std::to_string(min_points) + " (a longer recording)");
  }
}

FitResult Ended(FitResult result, FitTermination termination, std::string message,
                const Problem& P) {
  result.summary.termination = termination;
  result.summary.message = std::move(message);
  result.summary.evaluations = P.evaluations();
  return result;
}

// The chosen fit into the result's model and summary.
void Summarise(const StructureFit& best, bool drift, int n_tau, FitResult* result) {
  result->model = ToModel(best, drift);
  result->gm = best.structure.gm;
  result->sin = best.structure.sin;
  result->model_avar = best.eval.model;
  result->summary.termination = best.termination;
  result->summary.message = best.message;
  result->summary.deviance = best.eval.deviance;
  result->summary.objective = best.eval.objective;
  result->summary.parameters = CountParameters(best);
  result->summary.bic = Bic(best.eval.deviance, result->summary.parameters, n_tau);
}

// GLS weighting (docs/method.md §4.7): the correlation of the AVAR estimates across tau under a
// preliminary EDF-deviance fit of the power laws (and the candidates' sinusoids), converged,
// factored once for every structure. Not the widest structure: its over-fitted Gauss-Markov
// terms have near-equal local minima, so curves equal to 1e-11 gave pilots 1 % apart and fits
// 5e-4 apart; the power-law pilot is one minimum that moves with the curve.
void SetGlsCorrelation(const FitData& data, const FitOptions& options,
                       const std::vector<Structure>& structures, const Theta& seeds, Problem* P) {
  FitOptions pre = options;
  pre.weights = FitWeights::kEdf;
  pre.method = FitMethod::kVarpro;
  Problem P0(data, pre);
  // The power laws with the sinusoids of the widest candidate (most GM + sinusoid terms).
  Structure pilot = structures.front();
  for (const Structure& st : structures) {
    if (st.gm + st.sin > pilot.gm + pilot.sin) pilot = st;
  }
  pilot.gm = 0;
  StructureFit f = FitStructure(P0, pilot, seeds, pre, nullptr);
  if (!std::isfinite(f.eval.objective)) return;
  // To its stationary point, so L does not depend on where the polish stopped.
  RefineJointly(P0, seeds, nullptr, &f, /*deviance_too=*/true);
  const std::vector<double> r = AvarCorrelation(ToModel(f, options.drift), data.tau_s, data.tau0_s);
  P->set_correlation_factor(CholeskyLower(r, P->n()));
}

}  // namespace

FitResult FitNoiseModel(const FitData& data, const FitOptions& options, ProgressSink* sink) {
  const auto start_time = std::chrono::steady_clock::now();
  CheckInput(data, options);
  Problem P(data, options);
  const int max_gm = MaxGm(P, options);
  const Theta seeds = UsableSeeds(P, options, data.tau0_s);
  const std::vector<Structure> structures =
      CandidateStructures(P, options, max_gm, seeds, data.tau0_s);
  FitResult result;
  result.method = options.method;
  result.weights = options.weights;
  if (options.weights == FitWeights::kGls) SetGlsCorrelation(data, options, structures, seeds, &P);
  Selection selection = SelectStructure(P, structures, seeds, options, sink, &result.candidates);
  if (selection.cancelled)
    return Ended(std::move(result), FitTermination::kCancelled, "cancelled by the caller", P);
  if (!selection.found) {
    return Ended(std::move(result), FitTermination::kFailed, "no structure produced a finite fit",
                 P);
  }
  StructureFit best = std::move(selection.best);
  // Refit the chosen structure with the requested method when selection used varpro.
  if (structures.size() > 1 && options.method != FitMethod::kVarpro)
    best = FitStructure(P, best.structure, seeds, options, sink);
  Summarise(best, options.drift, P.n(), &result);
  P.excluded() = best.excluded;
  if (result.summary.usable()) result.detectability = Detectabilities(P, best, options.drift);
  if (options.bootstrap > 0 && result.summary.usable() && options.weights == FitWeights::kGls) {
    AddAsymptoticIntervals(P, best, options.drift, &result);
    if (structures.size() > 1)
      AddStructureUncertainty(P, best, selection.sane, options.drift, &result);
  } else if (options.bootstrap > 0 && result.summary.usable() &&
             options.method == FitMethod::kVarpro) {
    AddBootstrapIntervals(P, best, data, options, sink, &result);
  }
  result.summary.evaluations = P.evaluations();
  result.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace mocapnoise
