#pragma once
// Fitting the noise model (model.h) to an Allan-variance curve (docs/method.md §3-§4).
//
// Solvers share one model and one objective:
//  - kVarpro (default): amplitudes (h, q_c^2, A^2, R^2) by non-negative least squares inside
//    IRLS, a global grid only over the ordered correlation times, sinusoid frequencies seeded
//    from PSD lines, then NLopt LN_BOBYQA polish. Exact zeros for unused terms.
//  - kSaAco: the paper's multi-start simulated annealing refined by ACO_R (Socha & Dorigo
//    2008), over every parameter in log space with physical bounds; seeded.
//  - kLm: ordinary least squares by Levenberg-Marquardt (Eigen), the paper's baseline.
// Objectives: kGls (default), the Gamma deviance residuals weighted by the inverse correlation of
// the AVAR estimates across tau under a preliminary fit of the model (GMWM-style generalised
// least squares, docs/method.md §4.7); kEdf, the EDF-weighted Gamma deviance D = sum nu [s/M -
// ln(s/M) - 1] (the maximum-likelihood fit for s ~ Gamma(nu/2, 2M/nu)); kPaper, Eq. 13's sum (1 -
// M/s)^2; kOls, sum (s - M)^2.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/model.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {

class ProgressSink;

enum class FitMethod { kVarpro, kSaAco, kLm };
enum class FitWeights { kGls, kEdf, kPaper, kOls };

std::string_view FitMethodName(FitMethod m);    // "varpro", "sa-aco", "lm"
std::string_view FitWeightsName(FitWeights w);  // "gls", "edf", "paper", "ols"

// The curve to fit: AVAR (not ADEV) per tau with its EDF. Fit on an octave grid: neighbouring
// overlapping estimates are strongly correlated, octave-spaced ones nearly independent
// (Schlossberger & Howe), which the deviance and BIC assume.
struct FitData {
  std::vector<double> tau_s;
  std::vector<double> avar;  // mm^2
  std::vector<double> edf;
  double tau0_s = 1.0 / 120;
  int64_t samples = 0;  // length of the record (bounds f0 >= 2 / T)
  // Low-frequency periodogram of the series (AddLowFrequencyPeriodogram; empty: none): the
  // Hann-tapered one-sided periodogram (mm^2/Hz) of the lf_blocks block means of y, each
  // lf_block_s long, at the even Fourier indices k = 2, 4, ... (f = k / (lf_blocks lf_block_s)).
  // With kGls weights it joins the structure choice (docs/method.md §4.5).
  std::vector<double> lf_psd;
  int64_t lf_blocks = 0;
  double lf_block_s = 0;
};

// Adds the low-frequency periodogram of the series behind `data` to `fd`: 2048 block means of
// y, blocks touching a gap filled by linear interpolation; none when a block would hold fewer
// than 8 samples or more than 5 % of the blocks touch a gap.
void AddLowFrequencyPeriodogram(const PhaseData& data, FitData* fd);

// FitData from an OADEV curve. Each point's EDF is capped at the random-walk value
// (docs/method.md §3: "the conservative choice is the RW-type value") because in GM and sinusoid
// regions the identified alpha overstates the information; points without a usable EDF are
// left out.
FitData FitDataFromCurve(const std::vector<DeviationPoint>& curve, double tau0_s, int64_t samples);

struct FitOptions {
  FitMethod method = FitMethod::kVarpro;
  FitWeights weights = FitWeights::kGls;
  // Force the structure (number of Gauss-Markov terms K and sinusoids J); unset: choose
  // K = 0..max_gm and J = 0..max_sin by BIC with the sanity rules of docs/method.md §4.5.
  std::optional<int> gm, sin;
  int max_gm = 4;
  int max_sin = 2;
  bool drift = false;  // add the linear-drift term R^2 tau^2 / 2
  // Sinusoid frequency seeds (Hz), e.g. Welch peaks; frequencies are refined locally (+-10 %),
  // never searched globally (the sinusoid AVAR is multimodal in f0, docs/method.md §4.2).
  std::vector<double> f0_seeds_hz;
  TermForm form = TermForm::kSampled;
  // 95 % intervals: 0 switches them off. With the default kGls weights any value > 0 gives the
  // asymptotic GLS intervals (docs/method.md §4.6; no replicates, validated by series-level
  // simulation in bench/fit_study). With kEdf, kPaper or kOls weights it is the number of
  // parametric bootstrap replicates of the curve: each replicate redraws the curve
  // from the fitted model with each point's EDF (log-normal, correlated between adjacent
  // octaves as measured: 0.5 for white FM up to 0.88 for random walk) and refits the chosen
  // structure from the fitted correlation times. 200 replicates give 2.5/97.5 % percentiles
  // stable to a few percent in ~0.2 s a channel; 0 switches intervals off.
  int bootstrap = 200;
  uint64_t seed = 1;
  // A term is kept only where it carries at least this share of the model AVAR at some tau
  // (SigmaTheta uses 15 %).
  double min_share = 0.15;
  // The same for a sinusoid whose frequency came from a PSD line: the line already confirms
  // it, and without it a weak line's bump is taken up by a spurious Gauss-Markov term.
  double min_share_psd_line = 0.02;
  // Cap on objective evaluations for one structure (grid + polish, or SA + ACO_R, or LM).
  // sa-aco uses min(cap, 40000 D): MATLAB simulannealbnd's 3000 D a start over 10 starts,
  // plus 10000 D for ACO_R (D = number of parameters, 13 for the paper's model).
  int max_evaluations = 2000000;

  bool IsValid(std::string* error) const;
};

struct Interval {
  double lo = 0, hi = 0;
};

// How a fit ended. kRoundoffLimited is usable: NLopt stopped at its precision limit with the
// best point found; kFailed has no usable solution (FitSummary::message says why).
enum class FitTermination { kConverged, kMaxEvaluations, kRoundoffLimited, kFailed, kCancelled };

// "converged", "max_evaluations", "roundoff_limited", "failed", "cancelled" (the JSON words).
std::string_view FitTerminationName(FitTermination t);

// Like Ceres's Solver::Summary: how the fit ended, never silent garbage.
struct FitSummary {
  FitTermination termination = FitTermination::kFailed;
  std::string message;
  int64_t evaluations = 0;
  double deviance = 0;   // Gamma deviance of the final model (for every objective)
  double objective = 0;  // the objective the solver minimised
  double bic = 0;        // deviance + p ln(n_tau)
  int parameters = 0;    // p: nonzero amplitudes + correlation times + frequencies
  double seconds = 0;
  bool usable() const {
    return termination == FitTermination::kConverged ||
           termination == FitTermination::kRoundoffLimited ||
           termination == FitTermination::kMaxEvaluations;
  }
};

// Below this detectability (FitResult::detectability) the record cannot tell a term from the
// others' noise: "not seen" in the table (README), a linear interval from 0 for a power law,
// and no random walk on a noise map.
inline constexpr double kNotSeenDetectability = 2.0;

struct FitResult {
  NoiseModel model;
  int gm = 0, sin = 0;
  FitMethod method = FitMethod::kVarpro;
  FitWeights weights = FitWeights::kGls;
  FitSummary summary;
  // 95 % bootstrap intervals (absent when bootstrap = 0): h_m2, h_m1, h_0, h_1, h_2, drift,
  // then q_c and T_c of each GM term, then A and f0 of each sinusoid.
  bool has_ci = false;
  Interval ci_h_m2, ci_h_m1, ci_h_0, ci_h_1, ci_h_2, ci_drift;
  std::vector<std::pair<Interval, Interval>> ci_gauss_markov;  // (qc, tc_s)
  std::vector<std::pair<Interval, Interval>> ci_sinusoids;     // (amplitude, f0_hz)
  std::vector<double> model_avar;                              // at FitData::tau_s
  // Each term's detectability: the largest, over the fit's taus, of its fitted AVAR divided by
  // the standard error of the AVAR estimate there, M(tau) sqrt(2 / nu(tau)). >= 5: plainly in
  // the record; 2..5: marginal; < 2: the record cannot tell it from the others' noise. Order:
  // h_m2, h_m1, h_0, h_1, h_2, drift, the GM terms, the sinusoids (0 for a zero amplitude).
  // Below kNotSeenDetectability a term is read as not seen.
  std::vector<double> detectability;
  // Every structure tried during model-order selection: K, J, BIC (deviance + p ln n_tau), the
  // score they were ranked by (BIC, or with kGls the GLS objective plus the per-term penalties of
  // docs/method.md §4.5), and whether it passed the sanity rules.
  struct Candidate {
    int gm, sin;
    double bic, score;
    bool sane;
  };
  std::vector<Candidate> candidates;
};

// Throws SpecError for invalid options or data (fewer points than parameters,
// non-positive AVAR or EDF, K > 4 ...). `sink` may be null; cancellation ends with
// FitTermination::kCancelled.
FitResult FitNoiseModel(const FitData& data, const FitOptions& options, ProgressSink* sink);

// Lawson-Hanson non-negative least squares, min ||A x - b|| subject to x >= 0 (Lawson & Hanson
// 1974, ch. 23). A is column-major n x p (p <= 24). `warm`, if given, is a previous solution
// whose positive entries seed the active set. Exposed for tests.
std::vector<double> Nnls(const std::vector<double>& a_colmajor, int n, int p,
                         const std::vector<double>& b, const std::vector<double>* warm = nullptr);

}  // namespace mocapnoise
