// The weighted least-squares problem (docs/method.md §3): objectives, and the amplitudes of given
// nonlinear parameters by NNLS inside IRLS (§4.1).

#include "fit/problem.h"

#include <algorithm>
#include <cmath>

namespace mocapnoise::fit_internal {

namespace {
// Floor of the model AVAR in the EDF weights, so a zero model value gives a huge but finite
// weight.
constexpr double kMinWeightedAvar = 1e-300;
// Bounds of the nonlinear parameters (docs/method.md §4.2). A GM term's AVAR bump peaks near
// tau ~ 2 T_c, so T_c within the curve is [tau_min, tau_max] / kBumpTauPerTc; below that a
// term is white noise, above it random walk.
constexpr double kBumpTauPerTc = 2;
// T_c at least two sample intervals: a GM term with a shorter one is white noise already at
// tau0.
constexpr double kMinTcSamples = 2;
// f0 from two cycles a record (T_record = samples * tau0) up to Nyquist (kNyquistPerRate of
// the sample rate), docs/method.md §4.2.
constexpr double kMinCyclesPerRecord = 2;
constexpr double kNyquistPerRate = 0.5;
// The f0 floor when FitData::samples gives no record length.
constexpr double kF0FloorWithoutLengthHz = 1e-6;
}  // namespace

double GammaDevianceTerm(double r) {
  const double u = r - 1;
  if (std::abs(u) >= 0.1) return u - std::log(r);
  // u - log1p(u) = sum_{k>=2} (-1)^k u^k / k; |u| < 0.1: 16 terms reach 1e-17 relative.
  double term = u * u, sum = 0;
  for (int k = 2; k < 18; ++k) {
    sum += (k % 2 == 0 ? term : -term) / k;
    term *= u;
  }
  return sum;
}

double DevianceResidual(double nu, double r) {
  return std::copysign(std::sqrt(std::max(0.0, nu * GammaDevianceTerm(r))), r - 1);
}

double DevianceResidualSlope(double nu, double r) {
  if (std::abs(r - 1) < 1e-6) return std::sqrt(nu / 2) * (1 - 2 * (r - 1) / 3);
  return nu * (1 - 1 / r) / (2 * DevianceResidual(nu, r));
}

Problem::Problem(const FitData& d, const FitOptions& o)
    : d_(d), o_(o), lf_(o.weights == FitWeights::kGls && !o.drift ? d : FitData{}) {
  grid_.tau0_s = d.tau0_s;
  grid_.form = o.form;
  n_ = int(d.tau_s.size());
  // T_c within the curve and above two samples; f0 above two cycles a record and below Nyquist.
  tc_lo_ = std::max(kMinTcSamples * d.tau0_s, d.tau_s.front() / kBumpTauPerTc);
  tc_hi_ = d.tau_s.back() / kBumpTauPerTc;
  f_lo_ = d.samples > 0 ? kMinCyclesPerRecord / (double(d.samples) * d.tau0_s)
                        : kF0FloorWithoutLengthHz;
  f_hi_ = kNyquistPerRate / d.tau0_s;
  for (int j = 0; j < kPowerLaws + (o.drift ? 1 : 0); ++j) {
    std::vector<double> col(static_cast<size_t>(n_));
    for (int i = 0; i < n_; ++i) col[size_t(i)] = PowerColumn(j, d.tau_s[size_t(i)]);
    fixed_.push_back(std::move(col));
  }
}

double Problem::PowerColumn(int j, double tau) const {
  switch (j) {
    case 0:
      return RandomWalkAvar(tau, grid_);
    case 1:
      return FlickerAvar(tau, grid_);
    case 2:
      return WhiteAvar(tau, grid_);
    case 3:
      return BlueAvar(tau, grid_);
    case 4:
      return VioletAvar(tau, grid_);
    default:
      return DriftAvar(tau, grid_);
  }
}

double Problem::Deviance(const std::vector<double>& model) const {
  const std::vector<double>& s = this->s();
  double dev = 0;
  for (int i = 0; i < n_; ++i) {
    const double m = model[size_t(i)];
    if (!(m > 0)) return std::numeric_limits<double>::infinity();
    const double r = s[size_t(i)] / m;
    dev += d_.edf[size_t(i)] * GammaDevianceTerm(r);
  }
  return dev;
}

void Problem::Whiten(std::vector<double>& v) const {
  if (chol_.empty()) return;
  const size_t n = v.size();
  for (size_t i = 0; i < n; ++i) {
    double x = v[i];
    for (size_t k = 0; k < i; ++k) x -= chol_[i * n + k] * v[k];
    v[i] = x / chol_[i * n + i];
  }
}

bool Problem::GlsResiduals(const std::vector<double>& model, std::vector<double>* z) const {
  // Deviance residuals sign(r - 1) sqrt(nu (r - ln r - 1)), r = s / M, whitened: their sum of
  // squares is the deviance when the taus are uncorrelated (docs/method.md §4.7).
  const std::vector<double>& s = this->s();
  z->resize(static_cast<size_t>(n_));
  for (int i = 0; i < n_; ++i) {
    const double m = model[size_t(i)];
    if (!(m > 0)) return false;
    const double r = s[size_t(i)] / m;
    (*z)[size_t(i)] = DevianceResidual(d_.edf[size_t(i)], r);
  }
  Whiten(*z);
  return true;
}

double Problem::Objective(const std::vector<double>& model) const {
  const std::vector<double>& s = this->s();
  switch (o_.weights) {
    case FitWeights::kGls: {
      std::vector<double> z;
      if (!GlsResiduals(model, &z)) return std::numeric_limits<double>::infinity();
      double q = 0;
      for (double v : z) q += v * v;
      return q;
    }
    case FitWeights::kEdf:
      return Deviance(model);
    case FitWeights::kPaper: {
      double sum = 0;
      for (int i = 0; i < n_; ++i) sum += std::pow(1 - model[size_t(i)] / s[size_t(i)], 2);
      return sum;
    }
    case FitWeights::kOls: {
      double sum = 0, norm = 0;
      for (int i = 0; i < n_; ++i) {
        sum += std::pow(s[size_t(i)] - model[size_t(i)], 2);
        norm += s[size_t(i)] * s[size_t(i)];
      }
      return sum / norm;
    }
  }
  return 0;
}

Evaluation Problem::Evaluate(const Theta& th, int max_passes) {
  ++evaluations_;
  const auto& cols = Columns(th);
  const int p = int(cols.size());
  const std::vector<double>& s = this->s();
  std::vector<double> w(static_cast<size_t>(n_));
  std::vector<double> model(s);  // IRLS starts from the measured values
  Evaluation ev;
  const bool gls = o_.weights == FitWeights::kGls;
  const int passes = o_.weights == FitWeights::kEdf || gls ? max_passes : 1;
  std::vector<double> a(static_cast<size_t>(n_) * static_cast<size_t>(p)),
      b(static_cast<size_t>(n_));
  std::vector<double> c;
  for (int pass = 0; pass < passes; ++pass) {
    for (int i = 0; i < n_; ++i) {
      switch (o_.weights) {
        case FitWeights::kGls:
        case FitWeights::kEdf:
          w[size_t(i)] =
              std::sqrt(d_.edf[size_t(i)] / 2) / std::max(model[size_t(i)], kMinWeightedAvar);
          break;
        case FitWeights::kPaper:
          w[size_t(i)] = 1 / s[size_t(i)];
          break;
        case FitWeights::kOls:
          w[size_t(i)] = 1;
          break;
      }
      b[size_t(i)] = w[size_t(i)] * s[size_t(i)];
    }
    std::vector<double> col(static_cast<size_t>(n_));
    for (int j = 0; j < p; ++j) {
      const bool off = j < int(excluded_.size()) && excluded_[size_t(j)];
      for (int i = 0; i < n_; ++i)
        col[size_t(i)] = off ? 0.0 : w[size_t(i)] * cols[size_t(j)][size_t(i)];
      if (gls) Whiten(col);  // generalised least squares: L^-1 W G c ~ L^-1 W s
      std::copy(col.begin(), col.end(), a.begin() + std::ptrdiff_t(size_t(j) * size_t(n_)));
    }
    if (gls) Whiten(b);
    c = Nnls(a, n_, p, b, pass > 0 ? &c : nullptr);
    double change = 0;
    for (int i = 0; i < n_; ++i) {
      double m = 0;
      for (int j = 0; j < p; ++j) m += c[size_t(j)] * cols[size_t(j)][size_t(i)];
      if (model[size_t(i)] > 0) change = std::max(change, std::abs(m / model[size_t(i)] - 1));
      model[size_t(i)] = m;
    }
    if (pass > 0 && change < kIrlsTolerance) break;
  }
  ev.c = std::move(c);
  ev.model = model;
  ev.deviance = Deviance(model);
  ev.objective = Objective(model);
  if (!std::isfinite(ev.objective)) ev.objective = std::numeric_limits<double>::infinity();
  return ev;
}

const std::vector<std::vector<double>>& Problem::Columns(const Theta& th) {
  const size_t p = fixed_.size() + th.tc_s.size() + th.f0_hz.size();
  if (cache_.size() != p) {
    cache_ = fixed_;
    cache_.resize(p, std::vector<double>(static_cast<size_t>(n_)));
  }
  size_t j = fixed_.size();
  for (double tc : th.tc_s) {
    for (int i = 0; i < n_; ++i)
      cache_[j][size_t(i)] = GaussMarkovAvar(d_.tau_s[size_t(i)], tc, grid_);
    ++j;
  }
  for (double f : th.f0_hz) {
    for (int i = 0; i < n_; ++i) cache_[j][size_t(i)] = SinusoidAvar(d_.tau_s[size_t(i)], f, grid_);
    ++j;
  }
  return cache_;
}

std::vector<double> Problem::ModelFor(const Theta& th, const std::vector<double>& c) {
  const auto& cols = Columns(th);
  std::vector<double> m(static_cast<size_t>(n_), 0.0);
  for (size_t j = 0; j < cols.size(); ++j) {
    for (int i = 0; i < n_; ++i) m[size_t(i)] += c[j] * cols[j][size_t(i)];
  }
  return m;
}

NoiseModel ToModel(const StructureFit& f, bool drift) {
  NoiseModel m;
  const auto& c = f.eval.c;
  m.h_m2 = c[0];
  m.h_m1 = c[1];
  m.h_0 = c[2];
  m.h_1 = c[3];
  m.h_2 = c[4];
  size_t i = kPowerLaws;
  if (drift) m.drift = std::sqrt(c[i++]);
  for (int k = 0; k < f.structure.gm; ++k)
    m.gauss_markov.push_back({std::sqrt(c[i++]), f.theta.tc_s[size_t(k)]});
  for (int j = 0; j < f.structure.sin; ++j)
    m.sinusoids.push_back({std::sqrt(c[i++]), f.theta.f0_hz[size_t(j)]});
  return m;
}

int CountParameters(const StructureFit& f) {
  int p = f.structure.gm + f.structure.sin;
  for (double c : f.eval.c) p += c > 0;
  return p;
}

}  // namespace mocapnoise::fit_internal
