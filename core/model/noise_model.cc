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

// C(x) = 1 - (3 - 4 e^-x + e^-2x) / (2x), the bracket of Eq. 9, to a few ulp for every x > 0.
// Below x = 1 the direct form loses ~1/x^2 of its digits (1e-10 at x = 1e-3), so it is summed
// as its series  sum_{k>=3} (-1)^(k+1) (2^k - 4) x^(k-1) / (2 k!)  (alternating, terms
// falling at least 2.5x each, 24 terms under 1e-17 of the first).
double GaussMarkovBracket(double x) {
  if (x >= 1) return 1 - (std::expm1(-2 * x) - 4 * std::expm1(-x)) / (2 * x);
  double sum = 0;
  double power = x * x / 6;  // x^(k-1) / k! at k = 3
  double two_k = 8;
  for (int k = 3; k < 27; ++k) {
    const double term = (two_k - 4) * power / 2;
    sum += (k % 2 == 1) ? term : -term;
    two_k *= 2;
    power *= x / (k + 1);
  }
  return sum;
}

// C'(x), by the series of C differentiated term by term below x = 1.
double GaussMarkovBracketSlope(double x) {
  if (x >= 1) {
    const double e3 = std::expm1(-2 * x) - 4 * std::expm1(-x);  // 3 - 4 e^-x + e^-2x
    const double de3 = 4 * std::exp(-x) - 2 * std::exp(-2 * x);
    return -de3 / (2 * x) + e3 / (2 * x * x);
  }
  double sum = 0;
  double power = x / 6;  // x^(k-2) / k! at k = 3
  double two_k = 8;
  for (int k = 3; k < 28; ++k) {
    const double term = (two_k - 4) * (k - 1) * power / 2;
    sum += (k % 2 == 1) ? term : -term;
    two_k *= 2;
    power *= x / (k + 1);
  }
  return sum;
}

// H(x) = 2 C(x)/x - C'(x): below x = 1 from C's series, whose first term H leaves out
// exactly (H = sum_{k>=4} c_k (3 - k) x^(k-2), c_k the coefficients of C).
double GaussMarkovBracketH(double x) {
  if (x >= 1) return 2 * GaussMarkovBracket(x) / x - GaussMarkovBracketSlope(x);
  double sum = 0;
  double power = x * x / 24;  // x^(k-2) / k! at k = 4
  double two_k = 16;
  for (int k = 4; k < 30; ++k) {
    const double c_k = (two_k - 4) * power / 2 * ((k % 2 == 1) ? 1 : -1);
    sum += c_k * (3 - k);
    two_k *= 2;
    power *= x / (k + 1);
  }
  return sum;
}

// W(a) = 3 (sinh a - a)/a - (cosh a - 1) = -sum_{k>=2} (2k - 2) a^(2k) / (2k+1)!, for a < 1.
double ThreeSOverAMinusSlope(double a) {
  double sum = 0, power = std::pow(a, 4) / 120;  // a^(2k) / (2k+1)! at k = 2
  for (int k = 2; k < 14; ++k) {
    sum -= (2 * k - 2) * power;
    power *= a * a / ((2 * k + 2) * (2 * k + 3));
  }
  return sum;
}

// coth(a/2) - 2/a = (z cosh z - sinh z) / (z sinh z), z = a/2, the numerator summed as
// sum_{k>=1} 2k z^(2k+1) / (2k+1)! (positive terms), for a < 1.
double CothHalfMinusTwoOver(double a) {
  const double z = a / 2;
  double numerator = 0, power = z * z * z / 6;  // z^(2k+1) / (2k+1)! at k = 1
  for (int k = 1; k < 14; ++k) {
    numerator += 2 * k * power;
    power *= z * z / ((2 * k + 2) * (2 * k + 3));
  }
  return numerator / (z * std::sinh(z));
}

// sinh(a) - a, without the cancellation of the direct form for small a.
double SinhMinusArgument(double a) {
  if (a >= 1) return std::sinh(a) - a;
  double sum = 0, term = a * a * a / 6;  // a^k / k! at k = 3
  for (int k = 3; k < 25; k += 2) {
    sum += term;
    term *= a * a / ((k + 1) * (k + 2));
  }
  return sum;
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
    // AR(1) with phi = exp(-a), a = tau0/Tc, and variance sigma^2 = Tc/2 (per unit q_c^2):
    // (sigma^2/m^2) [m (1+phi)/(1-phi) - phi (1-phi^m)(3-phi^m)/(1-phi)^2]   (docs/method.md
    // §1.4). With phi/(1-phi)^2 = 1/(4 sinh^2(a/2)) and (1-phi^m)(3-phi^m) = 2ma (1 - C(ma))
    // the bracket is 2m [(sinh a - a) + a C(ma)] / (4 sinh^2(a/2)): a sum of positive terms,
    // where the first form cancels to ~(tau/Tc)^2 of its size (1e-10 relative at tau0/Tc =
    // 1e-3, enough to make a fit's T_c derivative noise).
    const double md = *m;
    const double a = g.tau0_s / tc;
    double bracket;
    if (a < 1) {
      const double s = std::sinh(a / 2);
      bracket = 2 * md * (SinhMinusArgument(a) + a * GaussMarkovBracket(md * a)) / (4 * s * s);
    } else {
      // The same over e = exp(-a), finite for any a: 2m [(1-e^2)/2 - e a (1 - C)] / (1-e)^2.
      const double e = std::exp(-a);
      const double one_minus_e = -std::expm1(-a);
      bracket = 2 * md * ((1 - e * e) / 2 - e * a * (1 - GaussMarkovBracket(md * a))) /
                (one_minus_e * one_minus_e);
    }
    return std::max(0.0, tc / 2 / (md * md) * bracket);
  }
  // Eq. 9: (Tc^2/tau) [1 - (Tc/(2 tau)) (3 - 4 e^{-tau/Tc} + e^{-2 tau/Tc})].
  return tc * tc / tau * GaussMarkovBracket(tau / tc);
}

double GaussMarkovAvarDlnTc(double tau, double tc, const ModelGrid& g) {
  const double avar = GaussMarkovAvar(tau, tc, g);
  if (auto m = Factor(tau, g)) {
    // avar = (tau0/m) G(a), a = tau0/Tc, G = N/(a D) with N = S(a) + a C(ma), S = sinh a - a,
    // D = 4 sinh^2(a/2) (GaussMarkovAvar), so d avar/d ln Tc = -(tau0/m) a G'(a).
    const double md = *m;
    const double a = g.tau0_s / tc;
    const double x = md * a;
    const double c = GaussMarkovBracket(x);
    if (a < 1) {
      // -a G' = [(W + S q) + a (m H(x) + C q)] / D, with q = coth(a/2) - 2/a,
      // W = 3S/a - S', H = 2C/x - C': the terms of -a G' that cancel to O(a m) of their size
      // (1 - a d ln G/da loses 1/(am) of its digits) are taken apart, each summed as a series.
      const double s = std::sinh(a / 2);
      const double q = CothHalfMinusTwoOver(a);
      const double sum = (ThreeSOverAMinusSlope(a) + SinhMinusArgument(a) * q) +
                         a * (md * GaussMarkovBracketH(x) + c * q);
      return g.tau0_s / md * sum / (4 * s * s);
    }
    // avar (1 - a d ln B/da), B = 2m N/D, with N and N' times 2 e^-a (finite for any a):
    // without cancellation for a >= 1.
    const double dc = GaussMarkovBracketSlope(x);
    const double e = std::exp(-a);
    const double one_minus_e = -std::expm1(-a);
    const double n2 = (1 - e * e) - 2 * e * a * (1 - c);
    const double dn2 = one_minus_e * one_minus_e + 2 * e * (c + x * dc);
    const double dlnb = dn2 / n2 - (1 + e) / one_minus_e;  // N'/N - coth(a/2)
    return avar * (1 - a * dlnb);
  }
  // avar = Tc^2/tau C(x), x = tau/Tc.
  const double x = tau / tc;
  return 2 * avar - tc * tc / tau * x * GaussMarkovBracketSlope(x);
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

double SinusoidAvarDlnF0(double tau, double f0, const ModelGrid& g) {
  CheckTau(tau);
  if (auto m = Factor(tau, g)) {
    // f0 d/df0 of sm^4 / (m^2 s1^2), sm = sin(pi f0 m tau0), s1 = sin(pi f0 tau0):
    // sm^3 [4 (pi f0 m tau0) cos(...) s1 - 2 sm (pi f0 tau0) cos(pi f0 tau0)] / (m^2 s1^3).
    const double x1 = kPi * f0 * g.tau0_s, xm = x1 * *m;
    const double s1 = std::sin(x1);
    if (s1 == 0) return 0;
    const double sm = std::sin(xm);
    return sm * sm * sm * (4 * xm * std::cos(xm) * s1 - 2 * sm * x1 * std::cos(x1)) /
           (*m * *m * s1 * s1 * s1);
  }
  // x d/dx of sin^4(x)/x^2, x = pi f0 tau.
  const double x = kPi * f0 * tau;
  const double s = std::sin(x);
  return s * s * s * (4 * x * std::cos(x) - 2 * s) / (x * x);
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
