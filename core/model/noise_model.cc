// Model-term AVAR expressions: docs/method.md §1.1 (power laws, Table 2 of the paper with the
// corrected blue constant), §1.2 (Eq. 9, Gauss-Markov), §1.3 (Eq. 11 with the outer square
// restored), §1.4 (exact AVAR of the sampled processes) and §2 (drift R^2 tau^2 / 2).

#include <cmath>

#include "mocapnoise/error.h"
#include "mocapnoise/model.h"

namespace mocapnoise {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Blue-noise constant 3*gamma - ln 2 (docs/method.md §1.1; the paper rounds it to 1.038).
constexpr double kBlueConstant = 3 * 0.57721566490153286 - 0.69314718055994531;

// tau = m tau0 with m a whole number (within 1e-9 relative), else nullopt.
std::optional<double> Factor(double tau_s, const ModelGrid& g) {
  if (g.form != TermForm::kSampled) return std::nullopt;
  const double m = std::round(tau_s / g.tau0_s);
  if (m < 1 || std::abs(tau_s / g.tau0_s - m) > 1e-9 * m) return std::nullopt;
  return m;
}

void CheckTau(double tau_s) {
  if (!(tau_s > 0) || !std::isfinite(tau_s)) {
    throw SpecError("noise model: tau must be positive, got " + std::to_string(tau_s));
  }
}

}  // namespace

bool NoiseModel::IsValid(std::string* error) const {
  auto bad = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  auto ok = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!ok(h_m2)) return bad("h_m2 must be finite and >= 0");
  if (!ok(h_m1)) return bad("h_m1 must be finite and >= 0");
  if (!ok(h_0)) return bad("h_0 must be finite and >= 0");
  if (!ok(h_1)) return bad("h_1 must be finite and >= 0");
  if (!ok(h_2)) return bad("h_2 must be finite and >= 0");
  if (!ok(drift)) return bad("drift must be finite and >= 0");
  for (size_t k = 0; k < gauss_markov.size(); ++k) {
    const auto& t = gauss_markov[k];
    if (!ok(t.qc)) return bad("gauss_markov[" + std::to_string(k) + "].qc must be finite and >= 0");
    if (!(t.tc_s > 0) || !std::isfinite(t.tc_s)) {
      return bad("gauss_markov[" + std::to_string(k) + "].tc_s must be positive");
    }
  }
  for (size_t k = 0; k < sinusoids.size(); ++k) {
    const auto& t = sinusoids[k];
    if (!ok(t.amplitude)) {
      return bad("sinusoids[" + std::to_string(k) + "].amplitude must be finite and >= 0");
    }
    if (!(t.f0_hz > 0) || !std::isfinite(t.f0_hz)) {
      return bad("sinusoids[" + std::to_string(k) + "].f0_hz must be positive");
    }
  }
  return true;
}

double RandomWalkAvar(double tau, const ModelGrid& g) {
  CheckTau(tau);
  if (auto m = Factor(tau, g)) {
    // Cumulative sum of steps of variance q = 2 pi^2 h tau0: q (2m^2 + 1) / (6m).
    const double q = 2 * kPi * kPi * g.tau0_s;
    return q * (2 * *m * *m + 1) / (6 * *m);
  }
  return 2 * kPi * kPi / 3 * tau;
}

double FlickerAvar(double tau, const ModelGrid&) {
  CheckTau(tau);
  return 2 * std::log(2.0);
}

double WhiteAvar(double tau, const ModelGrid&) {
  CheckTau(tau);
  return 1 / (2 * tau);  // exact for sampled white noise too
}

double BlueAvar(double tau, const ModelGrid& g) {
  CheckTau(tau);
  return (kBlueConstant + 3 * std::log(2 * kPi * g.fh() * tau)) / (4 * kPi * kPi * tau * tau);
}

double VioletAvar(double tau, const ModelGrid& g) {
  CheckTau(tau);
  return 3 * g.fh() / (4 * kPi * kPi * tau * tau);
}

double DriftAvar(double tau, const ModelGrid&) {
  CheckTau(tau);
  return tau * tau / 2;
}

double GaussMarkovAvar(double tau, double tc, const ModelGrid& g) {
  CheckTau(tau);
  if (!(tc > 0)) throw SpecError("noise model: T_c must be positive");
  if (auto m = Factor(tau, g)) {
    // AR(1) with phi = exp(-tau0/Tc) and variance sigma^2 = Tc/2 (per unit q_c^2):
    // (sigma^2/m^2) [m (1+phi)/(1-phi) - phi (1-phi^m)(3-phi^m)/(1-phi)^2].
    const double md = *m;
    const double one_minus_phi = -std::expm1(-g.tau0_s / tc);
    const double phi = 1 - one_minus_phi;
    const double one_minus_phim = -std::expm1(-md * g.tau0_s / tc);
    const double sigma2 = tc / 2;
    const double bracket = md * (1 + phi) / one_minus_phi - phi * one_minus_phim *
                                                                (2 + one_minus_phim) /
                                                                (one_minus_phi * one_minus_phi);
    return std::max(0.0, sigma2 / (md * md) * bracket);
  }
  // Eq. 9: (Tc^2/tau) [1 - (Tc/(2 tau)) (3 - 4 e^{-tau/Tc} + e^{-2 tau/Tc})].
  const double x = tau / tc;
  double bracket;
  if (x < 1e-3) {
    bracket = x * x / 3 - x * x * x / 4 + 7 * std::pow(x, 4) / 60 - std::pow(x, 5) / 24;
  } else {
    bracket = 1 - (std::expm1(-2 * x) - 4 * std::expm1(-x)) / (2 * x);
  }
  return tc * tc / tau * bracket;
}

double SinusoidAvar(double tau, double f0, const ModelGrid& g) {
  CheckTau(tau);
  if (auto m = Factor(tau, g)) {
    // Samples A sin(2 pi f0 k tau0 + phase): A^2 sin^4(pi f0 m tau0) / (m^2 sin^2(pi f0 tau0)).
    const double s1 = std::sin(kPi * f0 * g.tau0_s);
    if (s1 == 0) return 0;
    const double sm = std::sin(kPi * f0 * *m * g.tau0_s);
    return sm * sm * sm * sm / (*m * *m * s1 * s1);
  }
  const double x = kPi * f0 * tau;
  const double s = std::sin(x);
  return s * s * s * s / (x * x);
}

std::vector<ComponentCurve> ComponentAvar(const NoiseModel& model, std::span<const double> tau,
                                          const ModelGrid& grid) {
  std::string error;
  if (!model.IsValid(&error)) throw SpecError("noise model: " + error);
  if (!(grid.tau0_s > 0)) throw SpecError("noise model: tau0 must be positive");
  std::vector<ComponentCurve> out;
  auto add = [&](const std::string& name, double amplitude, auto column) {
    if (amplitude == 0) return;
    ComponentCurve c{name, {}};
    for (double t : tau) c.avar.push_back(amplitude * column(t));
    out.push_back(std::move(c));
  };
  add("random_walk", model.h_m2, [&](double t) { return RandomWalkAvar(t, grid); });
  add("flicker", model.h_m1, [&](double t) { return FlickerAvar(t, grid); });
  add("white", model.h_0, [&](double t) { return WhiteAvar(t, grid); });
  add("blue", model.h_1, [&](double t) { return BlueAvar(t, grid); });
  add("violet", model.h_2, [&](double t) { return VioletAvar(t, grid); });
  add("drift", model.drift * model.drift, [&](double t) { return DriftAvar(t, grid); });
  for (size_t k = 0; k < model.gauss_markov.size(); ++k) {
    const auto& gm = model.gauss_markov[k];
    add("gauss_markov_" + std::to_string(k + 1), gm.qc * gm.qc,
        [&](double t) { return GaussMarkovAvar(t, gm.tc_s, grid); });
  }
  for (size_t k = 0; k < model.sinusoids.size(); ++k) {
    const auto& s = model.sinusoids[k];
    add("sinusoid_" + std::to_string(k + 1), s.amplitude * s.amplitude,
        [&](double t) { return SinusoidAvar(t, s.f0_hz, grid); });
  }
  return out;
}

std::vector<double> TotalAvar(const NoiseModel& model, std::span<const double> tau,
                              const ModelGrid& grid) {
  std::vector<double> total(tau.size(), 0.0);
  for (const ComponentCurve& c : ComponentAvar(model, tau, grid)) {
    for (size_t i = 0; i < tau.size(); ++i) total[i] += c.avar[i];
  }
  return total;
}

}  // namespace mocapnoise
