#pragma once
// The simulation study of the automatic fit (issue 10, acceptance 1): synthetic recordings from
// cleaned paper rows (paper_rows.h), the default pipeline (Welch seeds, octave OADEV curve up to
// N/4, FitNoiseModel with default options, Hampel off), scored against the truth.
//
// "Visible" (the definition): a term's detectability is the largest, over the octave
// taus <= N/4, of its AVAR divided by the standard error of the AVAR estimate there,
// M(tau) sqrt(2 / nu(tau)), with M the true total AVAR and nu the EDF of the true model's local
// noise type (Greenhall, capped at the random-walk value like FitDataFromCurve). A term is
// visible at >= 5, marginal in [2, 5) (may be found or not), invisible below 2 (must not be
// found).
//
// A recording's structure is right when the number of fitted GM terms and of sinusoids each lie
// between the visible count and the visible + marginal count, and a visible h_-2 / h_0 is
// present in the fit. Coefficients scored: h_-2 and h_0 when visible, q_c and T_c of each
// visible GM term, A and f0 of each visible sinusoid; a visible term the fit lacks (or a fit
// without intervals) counts as a miss for each of its coefficients.

#include <cstdint>
#include <string>
#include <vector>

#include "mocapnoise/fit.h"
#include "study/paper_rows.h"

namespace mocapnoise::study {

constexpr double kVisible = 5.0;
constexpr double kMarginal = 2.0;

struct StudyOptions {
  int64_t samples = int64_t{1} << 21;
  double rate_hz = 120;
  int seeds = 8;
  uint64_t first_seed = 1;
  int threads = 2;  // recordings fitted at once
  FitOptions fit;   // the default pipeline's options (f0 seeds come from the PSD)
};

// Detectability of each term of `truth` on the octave grid of the study (ComponentAvar order and
// names).
struct TermTruth {
  std::string name;
  double detectability = 0;
};
std::vector<TermTruth> TruthDetectability(const NoiseModel& truth, int64_t samples, double rate_hz);

struct RecordingScore {
  std::string row;
  uint64_t seed = 0;
  int fit_gm = 0, fit_sin = 0;
  int visible_gm = 0, marginal_gm = 0, visible_sin = 0, marginal_sin = 0;
  bool structure_right = false;
  int coefficients = 0, inside = 0;
  double h0_relative_width = -1;  // (hi - lo) / truth when h_0 is visible and has an interval
  double seconds = 0;
  // Goodness-of-fit p-values (FitGoodness, docs/method.md §10) and, for comparison, the deviance
  // against chi-square(n - p) as if the octave points were independent; -1 without a fit.
  double gof_p = -1, gof_p_deviance = -1;
  std::string misses;  // one "; "-separated note per coefficient outside its interval
  std::string fitted;  // the fitted terms with their intervals and detectabilities
};

// One synthetic recording of `truth` through the pipeline up to the fit's input: the octave
// OADEV curve and the Welch peak frequencies (the fit's f0 seeds).
FitData SimulateCurve(const NoiseModel& truth, uint64_t seed, const StudyOptions& o,
                      std::vector<double>* f0_seeds_hz);

RecordingScore RunRecording(const CleanedRow& row, uint64_t seed, const StudyOptions& o);

// Every (row, seed) pair, `o.threads` recordings at a time; in row-then-seed order.
std::vector<RecordingScore> RunStudy(const std::vector<CleanedRow>& rows, const StudyOptions& o);

struct StudySummary {
  int recordings = 0, structure_right = 0, coefficients = 0, inside = 0;
  double median_h0_width = -1;  // over recordings with a visible h_0 and an interval
  // Over recordings whose structure is right: how many, and how many the goodness of fit rejects
  // at p < 0.01 (about 1 % if it is calibrated), with FitGoodness and with the naive deviance.
  int gof_tested = 0, gof_rejected = 0, gof_rejected_deviance = 0;
  double structure_rate() const { return recordings ? double(structure_right) / recordings : 0; }
  double coverage() const { return coefficients ? double(inside) / coefficients : 0; }
};
StudySummary Summarise(const std::vector<RecordingScore>& scores);

// Acceptance 1 of issue 10: >= 90 % structures right, >= 90 % coverage, median h_0 width <= 5 %.
bool MeetsAcceptance(const StudySummary& s);

}  // namespace mocapnoise::study
