// Ordinary least squares on all parameters (log10, clamped into FullBounds) by Eigen's
// Levenberg-Marquardt with forward differences: the paper's baseline.

#include <algorithm>
#include <cmath>
#include <string>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <vector>

#include "fit/full_params.h"
#include "fit/solvers.h"

namespace mocapnoise::fit_internal {

namespace {

// Start: every amplitude at 1e-3 of the largest AVAR (all terms small, none dominant).
constexpr double kStartAmplitudeShare = 1e-3;
// Eigen's maxfev counts residual calls, not the D more of each forward-difference Jacobian:
// so max_evaluations / (D + 1), and never fewer than 100.
constexpr int kMinMaxfev = 100;

struct LmFunctor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  Problem* P;
  Structure st;
  bool drift;
  const FullParams* bounds;
  double scale;
  int inputs_, values_;
  int inputs() const { return inputs_; }
  int values() const { return values_; }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    std::vector<double> v(static_cast<size_t>(x.size()));
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      // log10 parameters clamped into the bounds (LM itself is unconstrained)
      v[size_t(i)] = std::clamp(x(i), bounds->lo[size_t(i)], bounds->hi[size_t(i)]);
    }
    std::vector<double> m = FullModel(*P, st, drift, v);
    const std::vector<double>& s = P->s();
    for (int i = 0; i < values_; ++i) r(i) = (s[size_t(i)] - m[size_t(i)]) / scale;
    return 0;
  }
};

// Amplitudes at kStartAmplitudeShare of smax, T_c spread evenly over the log range, f0 at the
// seeds; clamped into the bounds.
Eigen::VectorXd StartPoint(const Problem& P, const Structure& st, const Theta& seeds, bool drift,
                           const FullParams& b, double smax) {
  const int D = int(b.lo.size());
  Eigen::VectorXd x(D);
  int i = 0;
  for (int j = 0; j < kPowerLaws + (drift ? 1 : 0); ++j)
    x(i++) = std::log10(kStartAmplitudeShare * smax);
  for (int k = 0; k < st.gm; ++k) x(i++) = std::log10(kStartAmplitudeShare * smax);
  for (int k = 0; k < st.gm; ++k) {
    x(i++) = std::log10(P.tc_lo()) +
             (k + 1.0) / (st.gm + 1.0) * (std::log10(P.tc_hi()) - std::log10(P.tc_lo()));
  }
  for (int j = 0; j < st.sin; ++j) x(i++) = std::log10(kStartAmplitudeShare * smax);
  for (int j = 0; j < st.sin; ++j) x(i++) = std::log10(seeds.f0_hz[size_t(j)]);
  for (int d = 0; d < D; ++d) x(d) = std::clamp(x(d), b.lo[size_t(d)], b.hi[size_t(d)]);
  return x;
}

FitTermination TerminationOf(Eigen::LevenbergMarquardtSpace::Status status) {
  using namespace Eigen::LevenbergMarquardtSpace;
  if (status == TooManyFunctionEvaluation) return FitTermination::kMaxEvaluations;
  const bool converged = status == RelativeReductionTooSmall || status == RelativeErrorTooSmall ||
                         status == RelativeErrorAndReductionTooSmall || status == CosinusTooSmall ||
                         status == FtolTooSmall || status == XtolTooSmall || status == GtolTooSmall;
  return converged ? FitTermination::kConverged : FitTermination::kFailed;
}

}  // namespace

StructureFit LmFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o) {
  const FullParams b = FullBounds(P, st, seeds, o.drift);
  const int D = int(b.lo.size());
  const double smax = *std::max_element(P.s().begin(), P.s().end());
  Eigen::VectorXd x = StartPoint(P, st, seeds, o.drift, b, smax);
  LmFunctor f{&P, st, o.drift, &b, smax, D, P.n()};
  Eigen::NumericalDiff<LmFunctor> nd(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<LmFunctor>> lm(nd);
  lm.parameters.maxfev = std::max(kMinMaxfev, o.max_evaluations / std::max(1, D + 1));
  const Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(x);
  std::vector<double> v(static_cast<size_t>(D));
  for (int d = 0; d < D; ++d) v[size_t(d)] = std::clamp(x(d), b.lo[size_t(d)], b.hi[size_t(d)]);
  StructureFit out = FullFit(P, st, o.drift, v);
  out.termination = TerminationOf(status);
  if (out.termination == FitTermination::kFailed)
    out.message = "Eigen LevenbergMarquardt status " + std::to_string(int(status));
  return out;
}

}  // namespace mocapnoise::fit_internal
