// EDF and chi-square bounds (noise identification: noise_id.cc).
//  - EDF: Greenhall & Riley, "Uncertainty of stability variances based on finite
//    differences", 35th PTTI (2003), eqs. 7-10 and Tables 1-3 (docs/method.md §3).
//  - TOTDEV EDF: NIST SP 1065 Table 7.
//  - Bounds: nu*s^2/chi2 (SP 1065 eq. 45).

#include <algorithm>
#include <cmath>
#include <limits>

#include "mocapnoise/error.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

// Generalised autocovariance s_w(t) for phase PSD exponent (alpha + 2) - eq. 7.
double Sw(double t, int alpha) {
  double at = std::abs(t);
  switch (alpha) {
    case 2:
      return -at;
    case 1:
      return t == 0 ? 0 : t * t * std::log(at);
    case 0:
      return at * at * at;
    case -1:
      return t == 0 ? 0 : -std::pow(t, 4) * std::log(at);
    case -2:
      return -std::pow(at, 5);
    case -3:
      return t == 0 ? 0 : std::pow(t, 6) * std::log(at);
    case -4:
      return std::pow(at, 7);
  }
  throw SpecError("Sw: alpha out of range");
}

// eq. 8; F = +inf selects the limit form s_w(t; alpha + 2).
double Sx(double t, double F, int alpha) {
  if (std::isinf(F)) return Sw(t, alpha + 2);
  return F * F * (2 * Sw(t, alpha) - Sw(t - 1 / F, alpha) - Sw(t + 1 / F, alpha));
}

// eq. 9: d-th binomial difference.
double Sz(double t, double F, int alpha, int d) {
  switch (d) {
    case 1:
      return 2 * Sx(t, F, alpha) - Sx(t - 1, F, alpha) - Sx(t + 1, F, alpha);
    case 2:
      return 6 * Sx(t, F, alpha) - 4 * Sx(t - 1, F, alpha) - 4 * Sx(t + 1, F, alpha) +
             Sx(t - 2, F, alpha) + Sx(t + 2, F, alpha);
    case 3:
      return 20 * Sx(t, F, alpha) - 15 * Sx(t - 1, F, alpha) - 15 * Sx(t + 1, F, alpha) +
             6 * Sx(t - 2, F, alpha) + 6 * Sx(t + 2, F, alpha) - Sx(t - 3, F, alpha) -
             Sx(t + 3, F, alpha);
  }
  throw SpecError("Sz: d out of range");
}

// eq. 10.
double BasicSum(double J, double M, double S, double F, int alpha, int d) {
  double s0 = Sz(0, F, alpha, d);
  double sum = s0 * s0;
  double sj = Sz(J / S, F, alpha, d);
  sum += (1 - J / M) * sj * sj;
  for (int64_t j = 1; j < int64_t(J); ++j) {
    double s = Sz(double(j) / S, F, alpha, d);
    sum += 2 * (1 - double(j) / M) * s * s;
  }
  return sum;
}

// Tables 1-3 (rows alpha = 2 .. -4, columns d = 1 .. 3).
struct A01 {
  double a0, a1;
};
A01 Table1(int alpha, int d) {
  static const A01 t[7][3] = {{{2. / 3, 1. / 3}, {7. / 9, 0.5}, {22. / 25, 2. / 3}},
                              {{0.840, 0.345}, {0.997, 0.616}, {1.141, 0.843}},
                              {{1.079, 0.368}, {1.033, 0.607}, {1.184, 0.848}},
                              {{-1, -1}, {1.048, 0.534}, {1.180, 0.816}},
                              {{-1, -1}, {1.302, 0.535}, {1.175, 0.777}},
                              {{-1, -1}, {-1, -1}, {1.194, 0.703}},
                              {{-1, -1}, {-1, -1}, {1.489, 0.702}}};
  return t[2 - alpha][d - 1];
}
A01 Table2(int alpha, int d) {
  static const A01 t[7][3] = {{{1.5, 0.5}, {35. / 18, 1.0}, {231. / 100, 1.5}},
                              {{78.6, 25.2}, {790.0, 410.0}, {9950.0, 6520.0}},
                              {{2. / 3, 1. / 6}, {2. / 3, 1. / 3}, {7. / 9, 0.5}},
                              {{-1, -1}, {0.852, 0.375}, {0.997, 0.617}},
                              {{-1, -1}, {1.079, 0.368}, {1.033, 0.607}},
                              {{-1, -1}, {-1, -1}, {1.053, 0.553}},
                              {{-1, -1}, {-1, -1}, {1.302, 0.535}}};
  return t[2 - alpha][d - 1];
}
A01 Table3(int d) {
  static const A01 t[3] = {{6.0, 4.0}, {15.23, 12.0}, {47.8, 40.0}};
  return t[d - 1];
}

double Binomial(int n, int k) {
  double r = 1;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

}  // namespace

std::string_view EdfModelName(EdfModel m) {
  return m == EdfModel::kSampled ? "sampled" : "stable32";
}

double GreenhallEdf(int alpha, int d, int64_t m_int, int64_t n_phase, bool overlapping,
                    bool modified, EdfModel model) {
  const double m = double(m_int), N = double(n_phase);
  if (alpha + 2 * d <= 1) throw SpecError("GreenhallEdf: needs alpha + 2d > 1");
  const double F = modified ? 1.0 : m;
  const double S = overlapping ? m : 1.0;
  const double L = m / F + m * d;
  const double M = 1 + std::floor(S * (N - L) / m);
  if (M < 1) return 0;
  const double J = std::min(M, (d + 1) * S);
  const double J_max = 100;
  const double r = M / S;
  if (modified) {
    if (J <= J_max) {
      double s0 = Sz(0, 1, alpha, d);
      return 1.0 / (BasicSum(J, M, S, 1, alpha, d) / (s0 * s0 * M));
    }
    if (r > d + 1) {
      A01 a = Table1(alpha, d);
      return 1.0 / ((a.a0 - a.a1 / r) / r);
    }
    double mp = J_max / r;
    double s0 = Sz(0, 1, alpha, d);
    return 1.0 / (BasicSum(J_max, J_max, mp, 1, alpha, d) / (s0 * s0 * J_max));
  }
  if (alpha <= 0) {
    if (J <= J_max) {
      // Greenhall & Riley's F = m below J_max (phase averaged over tau0); instantaneous
      // samples are their F = infinity limit, which the paper itself takes beyond J_max.
      const bool averaged = model == EdfModel::kStable32 && m * (d + 1) <= J_max;
      double mp = averaged ? m : std::numeric_limits<double>::infinity();
      double s0 = Sz(0, mp, alpha, d);
      return 1.0 / (BasicSum(J, M, S, mp, alpha, d) / (s0 * s0 * M));
    }
    if (r > d + 1) {
      A01 a = Table2(alpha, d);
      return 1.0 / ((a.a0 - a.a1 / r) / r);
    }
    double mp = J_max / r;
    double inf = std::numeric_limits<double>::infinity();
    double s0 = Sz(0, inf, alpha, d);
    return 1.0 / (BasicSum(J_max, J_max, mp, inf, alpha, d) / (s0 * s0 * J_max));
  }
  if (alpha == 1) {
    if (J <= J_max) {
      double s0 = Sz(0, m, 1, d);
      return 1.0 / (BasicSum(J, M, S, m, 1, d) / (s0 * s0 * M));
    }
    A01 b = Table3(d);
    double c = b.a0 + b.a1 * std::log(m);
    if (r > d + 1) {
      A01 a = Table2(alpha, d);
      return 1.0 / ((a.a0 - a.a1 / r) / (c * c * r));
    }
    double mp = J_max / r;
    return 1.0 / (BasicSum(J_max, J_max, mp, mp, 1, d) / (c * c * J_max));
  }
  // alpha == 2, unmodified.
  double K = std::ceil(r);
  if (K <= d) {
    double s0 = Sz(0, m, 2, d);
    return 1.0 / (BasicSum(J, M, S, m, 2, d) / (s0 * s0 * M));
  }
  double a0 = Binomial(4 * d, 2 * d) / std::pow(Binomial(2 * d, d), 2);
  double a1 = d / 2.0;
  return 1.0 / ((a0 - a1 / r) / M);
}

double TotdevEdf(int alpha, int64_t m, int64_t n_phase) {
  // SP 1065 Table 7: edf = b (T/tau) - c with T/tau = N/m.
  static const double b[3] = {1.50, 1.17, 0.93}, c[3] = {0.0, 0.22, 0.36};
  const double N = double(n_phase), md = double(m);
  if (alpha <= 0 && alpha >= -2) {
    int i = -alpha;
    return b[i] * N / md - c[i];
  }
  // PM noise: SP 1065 Table 5 (Howe-Allan-Barnes), as Stable32 does (checked against the
  // Keysight and GPS TOTDEV tables, alpha = 1 and 2).
  if (alpha == 2) return (N + 1) * (N - 2 * md) / (2 * (N - md));
  return std::exp(std::sqrt(std::log((N - 1) / (2 * md)) * std::log((2 * md + 1) * (N - 1) / 4)));
}

double EdfFor(Estimator e, int alpha, int64_t m, int64_t n_phase, EdfModel model) {
  auto clip = [](int a, int lo, int hi) { return std::clamp(a, lo, hi); };
  switch (e) {
    case Estimator::kAdev:
      return GreenhallEdf(clip(alpha, -2, 2), 2, m, n_phase, false, false, model);
    case Estimator::kOadev:
      return GreenhallEdf(clip(alpha, -2, 2), 2, m, n_phase, true, false, model);
    case Estimator::kMdev:
    case Estimator::kTdev:
      // At m = 1 MVAR is AVAR (the same N - 2 terms); F = 1 would average the phase over tau0.
      if (model == EdfModel::kSampled && m == 1) {
        return GreenhallEdf(clip(alpha, -2, 2), 2, m, n_phase, true, false, model);
      }
      return GreenhallEdf(clip(alpha, -2, 2), 2, m, n_phase, true, true, model);
    case Estimator::kHdev:
      return GreenhallEdf(clip(alpha, -4, 2), 3, m, n_phase, false, false, model);
    case Estimator::kOhdev:
      return GreenhallEdf(clip(alpha, -4, 2), 3, m, n_phase, true, false, model);
    case Estimator::kTotdev:
      // Sampled data, alpha <= 0: OADEV's EDF over the reflected record, N + 2m - 2 phase
      // points, so that it has TOTDEV's N - 2 terms. At m = 1 TOTDEV is OADEV; for large m
      // it tends to SP 1065 Table 7 (b N/m, the same b as Greenhall's asymptotes), whose
      // 1.5 N at m = 1 is more than twice the exact 2N/3.
      if (model == EdfModel::kSampled && alpha <= 0) {
        return GreenhallEdf(clip(alpha, -2, 2), 2, m, n_phase + 2 * m - 2, true, false, model);
      }
      return TotdevEdf(clip(alpha, -2, 2), m, n_phase);
  }
  return 0;
}

// ---- chi-square ----

// ln Γ(a) without std::lgamma's write of the global `signgam` (a data race when channels run
// on several threads; ThreadSanitizer reports it). a > 0 here, so the sign is always +.
static double LogGamma(double a) {
  int sign = 0;
  return ::lgamma_r(a, &sign);
}

double RegularizedGammaP(double a, double x) {
  if (!(a > 0) || !(x >= 0)) throw SpecError("RegularizedGammaP: a > 0, x >= 0");
  if (x == 0) return 0;
  const double log_prefix = -x + a * std::log(x) - LogGamma(a);
  if (x < a + 1) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (term < sum * 1e-17) break;
    }
    return std::min(1.0, sum * std::exp(log_prefix));
  }
  // Continued fraction for Q (modified Lentz).
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 1000000; ++i) {
    double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1) < 1e-16) break;
  }
  return std::max(0.0, 1.0 - std::exp(log_prefix) * h);
}

double ChiSquareQuantile(double p, double nu) {
  if (!(p > 0 && p < 1) || !(nu > 0)) {
    throw SpecError("ChiSquareQuantile: 0 < p < 1 and nu > 0");
  }
  // Wilson-Hilferty start, then safeguarded Newton on P(nu/2, x/2) = p.
  double z;
  {
    // Acklam-free normal quantile via bisection on erfc is enough here.
    double lo = -40, hi = 40;
    for (int i = 0; i < 200; ++i) {
      double mid = 0.5 * (lo + hi);
      (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
    }
    z = 0.5 * (lo + hi);
  }
  double k = 2.0 / (9.0 * nu);
  double x = nu * std::pow(std::max(1e-10, 1 - k + z * std::sqrt(k)), 3);
  double lo = 0, hi = std::max(1.0, nu * 10 + 100);
  if (!(x > lo && x < hi)) x = nu;
  const double a = nu / 2;
  for (int i = 0; i < 200; ++i) {
    double f = RegularizedGammaP(a, x / 2) - p;
    if (f < 0)
      lo = x;
    else
      hi = x;
    double log_pdf = (a - 1) * std::log(x / 2) - x / 2 - LogGamma(a) - std::log(2.0);
    double pdf = std::exp(log_pdf);
    double next = pdf > 0 ? x - f / pdf : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - x) <= 1e-14 * x) return next;
    x = next;
  }
  return x;
}

bool CurveOptions::IsValid(std::string* error) const {
  if (!(confidence > 0 && confidence < 1)) {
    if (error) *error = "confidence must be strictly between 0 and 1";
    return false;
  }
  if (threads < 0) {
    if (error) *error = "threads must be >= 0 (0 = every hardware thread)";
    return false;
  }
  if (fixed_alpha && (*fixed_alpha < -4 || *fixed_alpha > 2)) {
    if (error) *error = "alpha must be an integer from -4 to 2";
    return false;
  }
  return true;
}

std::vector<DeviationPoint> ComputeCurve(const PhaseData& data, Estimator e,
                                         std::span<const int64_t> factors,
                                         const CurveOptions& options, NoiseIdCache* ids) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError("CurveOptions: " + error);
  const double p_lo = (1 - options.confidence) / 2, p_hi = 1 - p_lo;
  const int dmax = (e == Estimator::kHdev || e == Estimator::kOhdev) ? 3 : 2;
  const int64_t nx = data.phase_points();
  std::vector<DeviationPoint> out;
  const std::vector<VarianceEstimate> all = EstimateVariances(data, e, factors, options.threads);
  NoiseIdCache own;
  NoiseIdCache& cache = ids ? *ids : own;
  for (size_t k = 0; k < factors.size(); ++k) {
    const int64_t m = factors[k];
    const VarianceEstimate& v = all[k];
    if (v.terms == 0) continue;
    DeviationPoint pt;
    pt.m = m;
    pt.tau_s = double(m) * data.tau0_s();
    pt.terms = v.terms;
    std::optional<int> alpha;
    if (options.fixed_alpha) {
      pt.alpha = *options.fixed_alpha;
    } else if (options.noise_id == CurveOptions::NoiseIdRule::kPerTau) {
      if (auto id = cache.Get(data, m, dmax)) alpha = id->alpha;
    } else {
      alpha = cache.DefaultAlpha(data, m, dmax);
    }
    if (alpha) {
      pt.alpha = *alpha;
      pt.alpha_identified = true;
    } else if (!options.fixed_alpha) {
      pt.alpha = 0;  // too few points to tell; white FM is the neutral choice
    }
    double var = v.variance;
    if (e == Estimator::kTotdev && options.totdev_bias_correction && pt.alpha <= -1) {
      const double a = pt.alpha == -1 ? 0.481 : 0.750;
      const double factor = 1 - a * double(m) / double(nx);
      if (factor > 0) {
        var /= factor;
        pt.bias_corrected = true;
      }
    }
    pt.dev = std::sqrt(var);
    // Gap-aware EDF: scale the phase-point count by the fraction of terms used.
    int64_t n_eff = nx;
    if (data.has_gaps()) {
      int64_t ideal = 0;
      switch (e) {
        case Estimator::kAdev:
          ideal = (nx - 1) / m - 1;
          break;
        case Estimator::kHdev:
          ideal = (nx - 1) / m - 2;
          break;
        case Estimator::kOadev:
          ideal = nx - 2 * m;
          break;
        case Estimator::kOhdev:
          ideal = nx - 3 * m;
          break;
        case Estimator::kMdev:
        case Estimator::kTdev:
          ideal = nx - 3 * m + 1;
          break;
        case Estimator::kTotdev:
          ideal = nx - 2;
          break;
      }
      if (ideal > 0 && v.terms < ideal) {
        n_eff = std::max<int64_t>(1, int64_t(double(nx) * double(v.terms) / double(ideal)));
      }
    }
    pt.edf = EdfFor(e, pt.alpha, m, n_eff, options.edf_model);
    if (pt.edf > 0 && std::isfinite(pt.edf)) {
      double chi_lo = ChiSquareQuantile(p_lo, pt.edf);
      double chi_hi = ChiSquareQuantile(p_hi, pt.edf);
      pt.lo = pt.dev * std::sqrt(pt.edf / chi_hi);
      pt.hi = pt.dev * std::sqrt(pt.edf / chi_lo);
    } else {
      pt.edf = 0;
      pt.lo = 0;
      pt.hi = std::numeric_limits<double>::infinity();
    }
    out.push_back(pt);
  }
  return out;
}

}  // namespace mocapnoise
