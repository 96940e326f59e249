// Asymptotic GLS intervals (docs/method.md §4.6): sigma^2 of the log parameters from (J^T J)^-1.

#include "fit/asymptotic.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "fit/model_selection.h"
#include "mocapnoise/model.h"

namespace mocapnoise::fit_internal {

namespace {

// Two-sided 95 % normal quantile.
constexpr double kZ95 = 1.959963984540054;
// Power laws (columns 0 .. kLongTauPowerLaws - 1: random walk, flicker) that stay free at zero
// in the covariance: they are the ones a long-T_c Gauss-Markov term trades against.
constexpr size_t kLongTauPowerLaws = 2;
// An absent long-T_c Gauss-Markov term at tc_hi / kMinTcRatio (about tau_max / 6) stays free at
// zero too: its rising q_c^2 tau / 3 is what a random walk absorbs when the selection misses
// such a term (bench/fit_study: h_m2 biased up 20-300 % beside missed 280-2000 s terms).
constexpr double kPhantomTcBelowHi = kMinTcRatio;

// dM / d log(theta) of the column that theta enters, times its amplitude, in closed form
// (the model's slopes, so the intervals are as smooth in the curve as the fit is).
std::vector<double> NonlinearDerivative(Problem& P, const StructureFit& best, size_t column,
                                        double theta, bool tc) {
  std::vector<double> d(static_cast<size_t>(P.n()));
  for (size_t i = 0; i < d.size(); ++i) {
    const double tau = P.tau_s()[i];
    d[i] = best.eval.c[column] * (tc ? GaussMarkovAvarDlnTc(tau, theta, P.grid())
                                     : SinusoidAvarDlnF0(tau, theta, P.grid()));
  }
  return d;
}

Interval LogInterval(double value, double sigma_log) {
  return {value * std::exp(-kZ95 * sigma_log), value * std::exp(kZ95 * sigma_log)};
}

// Pseudo-inverse of J^T J with J's columns scaled to unit norm first (the amplitudes of the
// dropped power laws enter linearly and differ from the log parameters by many decades).
Eigen::MatrixXd Covariance(const Eigen::MatrixXd& jac) {
  Eigen::VectorXd scale = jac.colwise().norm().transpose();
  for (Eigen::Index a = 0; a < scale.size(); ++a) {
    if (!(scale(a) > 0)) scale(a) = 1;
  }
  const Eigen::MatrixXd js = jac * scale.cwiseInverse().asDiagonal();
  const Eigen::MatrixXd info = js.transpose() * js;
  if (!info.allFinite()) return {};
  const Eigen::MatrixXd cov = info.completeOrthogonalDecomposition().pseudoInverse();
  return scale.cwiseInverse().asDiagonal() * cov * scale.cwiseInverse().asDiagonal();
}

}  // namespace

void AddAsymptoticIntervals(Problem& P, const StructureFit& best, bool drift, FitResult* result) {
  const int n = P.n();
  const StructureFit& f = best;
  std::vector<bool> weak(static_cast<size_t>(kPowerLaws));
  for (size_t j = 0; j < weak.size(); ++j) {
    // Not seen: a linear interval, [max(0, c - 1.96 sigma), c + 1.96 sigma]; in log form its
    // sigma of tens to hundreds gave intervals like [1e-133, 1e120].
    weak[j] = f.eval.c[j] > 0 && TermDetectability(P, f, j) < kNotSeenDetectability;
  }
  const auto& cols0 = P.Columns(f.theta);
  const size_t p = cols0.size();
  std::vector<std::vector<double>> deriv;  // dM/dphi per parameter
  std::vector<int> amp_index(p, -1);       // parameter of each column's log amplitude
  std::vector<int> zero_index(p, -1);      // parameter of a zero power law's linear amplitude
  std::vector<int> linear_index(p, -1);    // parameter of a weak power law's linear amplitude
  const size_t gm0 = size_t(P.fixed_columns());
  for (size_t j = 0; j < p; ++j) {
    const bool zero = (j < P.excluded().size() && P.excluded()[j]) || !(f.eval.c[j] > 0);
    // A power law the selection dropped (or NNLS put at zero) stays a free linear amplitude
    // here, so the others' intervals carry what it could have taken from them (§4.6).
    if (zero && j >= kLongTauPowerLaws) continue;
    const bool linear = !zero && j < weak.size() && weak[j];
    std::vector<double> d(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      d[size_t(i)] = (zero || linear ? 1.0 : f.eval.c[j]) * cols0[j][size_t(i)];
    }
    (zero ? zero_index : linear ? linear_index : amp_index)[j] = int(deriv.size());
    deriv.push_back(std::move(d));
  }
  // The phantom long-T_c term, unless a fitted one is already within kMinTcRatio of it.
  const double phantom_tc = P.tc_hi() / kPhantomTcBelowHi;
  bool have_long = false;
  for (double tc : f.theta.tc_s) have_long = have_long || tc * kMinTcRatio > phantom_tc;
  if (!have_long && phantom_tc > P.tc_lo()) {
    std::vector<double> d(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
      d[size_t(i)] = GaussMarkovAvar(P.tau_s()[size_t(i)], phantom_tc, P.grid());
    deriv.push_back(std::move(d));
  }
  std::vector<int> tc_index, f0_index;
  for (size_t k = 0; k < f.theta.tc_s.size(); ++k) {
    tc_index.push_back(int(deriv.size()));
    deriv.push_back(NonlinearDerivative(P, f, gm0 + k, f.theta.tc_s[k], true));
  }
  for (size_t k = 0; k < f.theta.f0_hz.size(); ++k) {
    f0_index.push_back(int(deriv.size()));
    deriv.push_back(
        NonlinearDerivative(P, f, gm0 + f.theta.tc_s.size() + k, f.theta.f0_hz[k], false));
  }
  const Eigen::Index q = Eigen::Index(deriv.size());
  Eigen::MatrixXd jac(n, q);
  for (Eigen::Index a = 0; a < q; ++a) {
    std::vector<double> v(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const double m = f.eval.model[size_t(i)];
      v[size_t(i)] = deriv[size_t(a)][size_t(i)] / (m * std::sqrt(2 / P.edf()[size_t(i)]));
    }
    P.Whiten(v);
    for (int i = 0; i < n; ++i) jac(i, a) = v[size_t(i)];
  }
  const Eigen::MatrixXd cov = Covariance(jac);
  if (cov.size() == 0 || !cov.allFinite()) return;
  // Birge ratio (the Particle Data Group's scale factor, PDG Review "Statistics"): where the
  // GLS objective exceeds its degrees of freedom the model misses part of the curve (a term
  // below detectability, an EDF off), and the errors grow by sqrt(Q / (n - p)); never shrunk.
  const Eigen::Index dof = Eigen::Index(n) - q;
  const double birge = dof >= 1 ? std::sqrt(std::max(1.0, f.eval.objective / double(dof))) : 1.0;
  auto sigma = [&](int a) { return birge * std::sqrt(std::max(0.0, cov(a, a))); };
  auto amplitude = [&](size_t j, bool square_root) {
    if (zero_index[j] >= 0) {  // [0, 1.96 sigma] for an amplitude at zero
      const double hi = kZ95 * sigma(zero_index[j]);
      return Interval{0, square_root ? std::sqrt(hi) : hi};
    }
    if (linear_index[j] >= 0) {  // a weak power law: linear, clipped at 0
      const double c = f.eval.c[j], s = kZ95 * sigma(linear_index[j]);
      return Interval{std::max(0.0, c - s), c + s};
    }
    if (amp_index[j] < 0) return Interval{0, 0};
    const double c = f.eval.c[j];
    return square_root ? LogInterval(std::sqrt(c), sigma(amp_index[j]) / 2)
                       : LogInterval(c, sigma(amp_index[j]));
  };
  result->has_ci = true;
  result->ci_h_m2 = amplitude(0, false);
  result->ci_h_m1 = amplitude(1, false);
  result->ci_h_0 = amplitude(2, false);
  result->ci_h_1 = amplitude(3, false);
  result->ci_h_2 = amplitude(4, false);
  result->ci_drift = drift ? amplitude(size_t(kPowerLaws), true) : Interval{0, 0};
  result->ci_gauss_markov.clear();
  result->ci_sinusoids.clear();
  for (size_t k = 0; k < f.theta.tc_s.size(); ++k) {
    result->ci_gauss_markov.push_back(
        {amplitude(gm0 + k, true), LogInterval(f.theta.tc_s[k], sigma(tc_index[k]))});
  }
  for (size_t k = 0; k < f.theta.f0_hz.size(); ++k) {
    result->ci_sinusoids.push_back({amplitude(gm0 + f.theta.tc_s.size() + k, true),
                                    LogInterval(f.theta.f0_hz[k], sigma(f0_index[k]))});
  }
}

std::vector<double> Detectabilities(Problem& P, const StructureFit& best, bool drift) {
  std::vector<double> d;
  for (size_t j = 0; j < size_t(kPowerLaws); ++j) d.push_back(TermDetectability(P, best, j));
  d.push_back(drift ? TermDetectability(P, best, size_t(kPowerLaws)) : 0.0);
  const size_t first = size_t(P.fixed_columns());
  for (size_t k = 0; k < best.theta.tc_s.size() + best.theta.f0_hz.size(); ++k)
    d.push_back(TermDetectability(P, best, first + k));
  return d;
}

}  // namespace mocapnoise::fit_internal
