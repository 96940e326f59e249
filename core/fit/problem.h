#pragma once
// The weighted least-squares problem shared by every solver (docs/method.md §3, §4.1): the curve,
// the model's columns for given nonlinear parameters, the objectives, and the amplitudes by NNLS.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "fit/whittle.h"
#include "mocapnoise/fit.h"
#include "mocapnoise/model.h"

namespace mocapnoise::fit_internal {

constexpr int kPowerLaws = 5;  // RW, flicker, white, blue, violet
// Sinusoid frequencies stay within a factor 1.1 (+-10 %) of their PSD seed: the sinusoid AVAR
// is multimodal in f0 (docs/method.md §4.2), so frequencies are refined, never searched.
constexpr double kF0SeedWindow = 1.1;
// Neighbouring Gauss-Markov correlation times differ by at least this factor; closer terms
// are indistinguishable on an octave grid.
constexpr double kMinTcRatio = 3.0;
// What a solver reports for a non-finite objective: finite, so the optimisers keep going.
constexpr double kNonFiniteObjective = 1e300;

// r - ln r - 1, the Gamma deviance of one point per unit EDF, without the cancellation of the
// direct form near r = 1 (there it is (r-1)^2/2 - (r-1)^3/3 + ...; the direct form loses
// ~1e-16/(r-1)^2 relative, which flattens Q to 1e-11 and stalls a Newton finish).
double GammaDevianceTerm(double r);
// The deviance residual of one point, sign(r - 1) sqrt(nu (r - ln r - 1)) with r = s / M, and
// its derivative in r, nu (1 - 1/r) / (2 d), which tends to sqrt(nu / 2) at r = 1.
double DevianceResidual(double nu, double r);
double DevianceResidualSlope(double nu, double r);

struct Structure {
  int gm = 0, sin = 0;
};

// Nonlinear parameters of one structure.
struct Theta {
  std::vector<double> tc_s, f0_hz;
};

struct Evaluation {
  double objective = std::numeric_limits<double>::infinity();
  double deviance = std::numeric_limits<double>::infinity();
  std::vector<double> c;  // amplitudes: power laws, [drift], GM q^2, sin A^2
  std::vector<double> model;
};

class Problem {
 public:
  Problem(const FitData& d, const FitOptions& o);

  int n() const { return n_; }
  int fixed_columns() const { return int(fixed_.size()); }
  double tc_lo() const { return tc_lo_; }
  double tc_hi() const { return tc_hi_; }
  double f_lo() const { return f_lo_; }
  double f_hi() const { return f_hi_; }
  const ModelGrid& grid() const { return grid_; }
  int64_t evaluations() const { return evaluations_; }
  const std::vector<double>& s() const { return s_ ? *s_ : d_.avar; }
  void set_target(const std::vector<double>* s) { s_ = s; }
  // Columns left out (power laws dropped by the share rule).
  std::vector<bool>& excluded() { return excluded_; }
  const std::vector<double>& tau_s() const { return d_.tau_s; }
  const std::vector<double>& edf() const { return d_.edf; }
  FitWeights weights() const { return o_.weights; }
  // The low-frequency Whittle term (whittle.h): usable with kGls weights, no drift term and a
  // periodogram in the FitData.
  const LowFrequencyLikelihood& low_frequency() const { return lf_; }

  // FitWeights::kGls: the lower Cholesky factor L (row-major n x n) of the correlation of the
  // AVAR estimates across tau (avar_correlation.h); until it is set, kGls is the EDF deviance.
  void set_correlation_factor(std::vector<double> l) { chol_ = std::move(l); }
  // Solves L z = v in place (nothing without a factor).
  void Whiten(std::vector<double>& v) const;

  double PowerColumn(int j, double tau) const;
  double Deviance(const std::vector<double>& model) const;
  double Objective(const std::vector<double>& model) const;
  // The whitened deviance residuals whose sum of squares is the kGls objective; false where
  // the model is not positive at every tau.
  bool GlsResiduals(const std::vector<double>& model, std::vector<double>* z) const;

  // Amplitudes by NNLS for fixed nonlinear parameters; IRLS for the Gamma deviance.
  // `max_passes` IRLS passes at most (the grid ranks with 2); stops early once the model
  // moves by less than kIrlsTolerance relative, i.e. at the maximum-likelihood fixed point.
  Evaluation Evaluate(const Theta& th, int max_passes = kIrlsPasses);

  // The model's columns for these nonlinear parameters, in a reused buffer (the fixed
  // power-law columns are copied once per column count); valid until the next call.
  const std::vector<std::vector<double>>& Columns(const Theta& th);

  // Model values for explicit amplitudes (SA-ACO, LM).
  std::vector<double> ModelFor(const Theta& th, const std::vector<double>& c);
  void CountEvaluation() { ++evaluations_; }

  static constexpr int kIrlsPasses = 4;
  static constexpr double kIrlsTolerance = 1e-6;

 private:
  const FitData& d_;
  const FitOptions& o_;
  ModelGrid grid_;
  int n_ = 0;
  double tc_lo_ = 0, tc_hi_ = 0, f_lo_ = 0, f_hi_ = 0;
  std::vector<std::vector<double>> fixed_;
  std::vector<bool> excluded_;
  std::vector<std::vector<double>> cache_;
  const std::vector<double>* s_ = nullptr;
  std::vector<double> chol_;
  LowFrequencyLikelihood lf_;
  int64_t evaluations_ = 0;
};

// One structure fitted by one solver.
struct StructureFit {
  Structure structure;
  Theta theta;
  Evaluation eval;
  std::vector<bool> excluded;  // power-law columns dropped by the share rule
  FitTermination termination = FitTermination::kFailed;
  std::string message;
};

NoiseModel ToModel(const StructureFit& f, bool drift);

// p: nonzero amplitudes + correlation times + frequencies.
int CountParameters(const StructureFit& f);

}  // namespace mocapnoise::fit_internal
