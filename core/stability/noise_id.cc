// Noise identification (docs/method.md §3, "Which alpha per tau").
//  - Per tau, as Stable32 does: Riley & Greenhall, "Power law noise identification using the
//    lag 1 autocorrelation", 18th EFTF (2004), for >= 30 decimated points; below that the B1
//    ratio (Barnes 1969; NIST SP 1065 §5.2.3) with R(n) = MVAR/AVAR for white vs flicker PM.
//  - The default alpha of a curve (NoiseIdCache::DefaultAlpha): identified on the octave grid
//    and held from one octave to the next unless the change is significant (two standard
//    errors beyond the rounding boundary), so that few-point identifications at long tau do not
//    make the EDF jump.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "mocapnoise/stability.h"
#include "util/large_buffer.h"

namespace mocapnoise {
namespace {

// Removes a least-squares polynomial of degree `deg` (1 or 2) in t = 0..n-1, with t scaled to
// [-1, 1] so the 3x3 normal equations are well conditioned; one pass, no n x 3 matrix.
void Detrend(std::vector<double>& v, int deg) {
  const int64_t n = int64_t(v.size());
  if (n <= deg + 1) return;
  const int k = deg + 1;
  double ata[3][3] = {}, atb[3] = {};
  const double scale = 2.0 / double(n - 1);
  for (int64_t i = 0; i < n; ++i) {
    const double t = double(i) * scale - 1.0;
    const double p[3] = {1.0, t, t * t};
    for (int r = 0; r < k; ++r) {
      atb[r] += p[r] * v[size_t(i)];
      for (int c = 0; c < k; ++c) ata[r][c] += p[r] * p[c];
    }
  }
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int r = 0; r < k; ++r) {
    b(r) = atb[r];
    for (int c = 0; c < k; ++c) A(r, c) = ata[r][c];
  }
  const Eigen::Vector3d coef = A.ldlt().solve(b);
  for (int64_t i = 0; i < n; ++i) {
    const double t = double(i) * scale - 1.0;
    v[size_t(i)] -= coef(0) + coef(1) * t + (deg == 2 ? coef(2) * t * t : 0.0);
  }
}

// Riley 2004 eq. 2. Double sums (relative error ~eps sqrt(n)), vectorisable.
double Lag1Acf(const std::vector<double>& v) {
  const size_t n = v.size();
  double mu = 0;
#pragma omp simd reduction(+ : mu)
  for (size_t i = 0; i < n; ++i) mu += v[i];
  mu /= double(n);
  double a = 0, b = 0;
  const size_t pairs = n > 0 ? n - 1 : 0;
#pragma omp simd reduction(+ : a)
  for (size_t i = 0; i < pairs; ++i) a += (v[i] - mu) * (v[i + 1] - mu);
#pragma omp simd reduction(+ : b)
  for (size_t i = 0; i < n; ++i) b += (v[i] - mu) * (v[i] - mu);
  return b > 0 ? a / b : 0.0;
}

// B1 = (standard variance of m-averages) / AVAR; theory by mu (SP 1065 §5.2.3).
double B1Theory(double N, int mu) {
  switch (mu) {
    case 2:
      return N * (N + 1) / 6.0;
    case 1:
      return N / 2.0;
    case 0:
      return N * std::log(N) / (2.0 * (N - 1) * std::log(2.0));
    case -1:
      return 1.0;
    case -2:
      return (N * N - 1) / (1.5 * N * (N - 1));
  }
  return N * (1 - std::pow(N, mu)) / (2 * (N - 1) * (1 - std::pow(2.0, mu)));
}

}  // namespace

std::optional<NoiseId> IdentifyNoise(const PhaseData& data, int64_t m, int dmax) {
  const std::span<const double> x = data.x();
  const int64_t n = data.phase_points();
  const bool phase = data.type() == DataType::kPhase;
  std::vector<double> v;
  v.reserve(size_t(n / m + 1));
  util::AdviseHugePages(v.data(), v.capacity() * sizeof(double));
  if (phase) {
    for (int64_t i = 0; i < n; i += m) {
      if (data.PointOk(i)) v.push_back(x[size_t(i)]);
    }
  } else {
    // m-averages of y from phase differences: (X_{(j+1)m} - X_{jm}) / (m tau0).
    const double scale = 1.0 / (double(m) * data.tau0_s());
    for (int64_t j = 0; (j + 1) * m < n; ++j) {
      if (data.SpanOk(j * m, (j + 1) * m)) v.push_back((x[(j + 1) * m] - x[j * m]) * scale);
    }
  }
  const int add = phase ? 2 : 0;
  if (v.size() >= 30) {
    Detrend(v, phase ? 2 : 1);
    for (int d = 0;; ++d) {
      double r1 = Lag1Acf(v);
      double rho = r1 / (1 + r1);
      if (rho < 0.25 || d >= dmax) {
        NoiseId id;
        id.alpha_real = -2 * (rho + d) + add;
        id.points = int64_t(v.size());
        // se(r1) ~ 1/sqrt(n) (Bartlett, white), through rho = r1 / (1 + r1) and alpha = -2 rho.
        const double slope = std::max(1e-3, (1 + r1) * (1 + r1));
        id.alpha_se = 2.0 / (slope * std::sqrt(double(v.size())));
        // The Allan family cannot tell anything below random-walk FM (its EDF needs alpha > -3).
        id.alpha = std::clamp(int(-std::nearbyint(2 * rho) - 2 * d) + add, dmax == 2 ? -2 : -4, 2);
        id.by_acf = true;
        return id;
      }
      for (size_t i = 0; i + 1 < v.size(); ++i) v[i] = v[i + 1] - v[i];
      v.pop_back();
      if (v.size() < 3) return std::nullopt;
    }
  }
  // B1 ratio with R(n) = MVAR/AVAR separating white from flicker PM.
  if (data.has_gaps()) return std::nullopt;
  const int64_t groups = (n - 1) / m;  // whole groups of m intervals
  const double N = double(groups);
  if (N < 4) return std::nullopt;
  VarianceEstimate avar = EstimateVariance(data, Estimator::kAdev, m);
  if (avar.terms == 0 || !(avar.variance > 0)) return std::nullopt;
  std::vector<double> ybar;
  const double scale = 1.0 / (double(m) * data.tau0_s());
  for (int64_t j = 0; (j + 1) * m < n; ++j) ybar.push_back((x[(j + 1) * m] - x[j * m]) * scale);
  long double mean = 0;
  for (double y : ybar) mean += y;
  mean /= ybar.size();
  long double ss = 0;
  for (double y : ybar) ss += (y - mean) * (y - mean);
  double b1 = double(ss / (ybar.size() - 1)) / avar.variance;
  // Boundaries between successive mu (geometric means of the theoretical values).
  const int mus[4] = {-2, -1, 0, 1};
  const int alphas[4] = {1, 0, -1, -2};  // alpha for mu (mu=-2 refined below)
  int pick = 3;
  for (int k = 0; k < 3; ++k) {
    double bound = std::sqrt(B1Theory(N, mus[k]) * B1Theory(N, mus[k + 1]));
    if (b1 < bound) {
      pick = k;
      break;
    }
  }
  NoiseId id;
  id.by_acf = false;
  id.alpha = alphas[pick];
  id.points = groups;
  id.b1 = b1;
  if (pick == 0) {
    VarianceEstimate mvar = EstimateVariance(data, Estimator::kMdev, m);
    VarianceEstimate oavar = EstimateVariance(data, Estimator::kOadev, m);
    if (mvar.terms > 0 && oavar.variance > 0) {
      double rn = mvar.variance / oavar.variance;
      double md = double(m);
      double avar_fpm = (1.038 + 3 * std::log(M_PI * md)) / (4 * M_PI * M_PI);
      double mvar_fpm = 3 * std::log(256.0 / 27.0) / (8 * M_PI * M_PI);
      double bound = std::sqrt((1.0 / md) * (mvar_fpm / avar_fpm));
      id.alpha = rn < bound ? 2 : 1;
      id.rn = rn;
      id.rn_bound = bound;
      // se(ln R) from the EDFs of MVAR and OAVAR (the smaller of white and flicker PM's).
      double inv_edf = 0;
      for (Estimator e : {Estimator::kMdev, Estimator::kOadev}) {
        const double nu = std::min(EdfFor(e, 1, m, n), EdfFor(e, 2, m, n));
        inv_edf += nu > 0 ? 2 / nu : std::numeric_limits<double>::infinity();
      }
      id.rn_se = std::sqrt(inv_edf);
    }
  }
  if (dmax == 2) id.alpha = std::max(id.alpha, -2);
  id.alpha_real = id.alpha;
  return id;
}

std::optional<NoiseId> NoiseIdCache::Get(const PhaseData& data, int64_t m, int dmax) {
  const auto key = std::make_pair(m, dmax);
  if (auto it = ids_.find(key); it != ids_.end()) return it->second;
  return ids_[key] = IdentifyNoise(data, m, dmax);
}

namespace {

// The B1 exponent mu of an alpha (SP 1065 §5.2.3: mu = -alpha - 1, with white and flicker PM
// both at mu = -2 and everything below random-walk FM at mu = 1).
int MuOf(int alpha) { return std::clamp(-alpha - 1, -2, 1); }

}  // namespace

double ChangeZ(const NoiseId& id, int held_alpha) {
  constexpr double kNone = -std::numeric_limits<double>::infinity();
  if (id.alpha == held_alpha) return kNone;
  if (id.by_acf) {
    // How far alpha_real lies beyond the rounding boundary of the held alpha.
    return id.alpha_se > 0 ? (std::abs(id.alpha_real - held_alpha) - 0.5) / id.alpha_se : kNone;
  }
  const int mu_held = MuOf(held_alpha), mu_new = MuOf(id.alpha);
  if (mu_new == mu_held) {
    // White vs flicker PM by R(n) = MVAR/OAVAR: flicker PM has the larger ratio.
    if (!(id.rn > 0) || !(id.rn_bound > 0) || !(id.rn_se > 0)) return kNone;
    const int dir = id.alpha == 1 ? 1 : -1;
    return dir * (std::log(id.rn) - std::log(id.rn_bound)) / id.rn_se;
  }
  const double n = double(id.points);
  if (!(n >= 4) || !(id.b1 > 0)) return kNone;
  const int dir = mu_new > mu_held ? 1 : -1;
  // How far ln B1 lies beyond the boundary towards the new class (the geometric mean of the
  // two theoretical values), in units of se(ln B1) ~ sqrt(2/(N-1) + 3/(N-1)): the variances of
  // the sample variance (N - 1 degrees of freedom) and of the non-overlapping AVAR (about
  // (N - 1)/1.5) for white FM, their positive covariance left out (so the test is cautious).
  const double boundary =
      0.5 * (std::log(B1Theory(n, mu_held)) + std::log(B1Theory(n, mu_held + dir)));
  return dir * (std::log(id.b1) - boundary) / std::sqrt(5.0 / (n - 1));
}

std::optional<int> NoiseIdCache::DefaultAlpha(const PhaseData& data, int64_t m, int dmax) {
  // The nearest octave 2^k to m in log tau.
  const int k = std::clamp(int(std::lround(std::log2(double(std::max<int64_t>(1, m))))), 0, 61);
  std::vector<std::optional<int>>& held = held_[dmax];
  while (int(held.size()) <= k) {
    const int64_t octave = int64_t(1) << held.size();
    std::optional<int> previous;
    for (auto it = held.rbegin(); it != held.rend() && !previous; ++it) previous = *it;
    const std::optional<NoiseId> id = Get(data, octave, dmax);
    if (!previous || !id) {
      held.push_back(previous ? previous : (id ? std::optional<int>(id->alpha) : std::nullopt));
      continue;
    }
    // A change on its own evidence, or on that of this octave and the next together (both
    // beyond the boundary, for the same new alpha; octaves are close to independent).
    const double z = ChangeZ(*id, *previous);
    bool change = z > kNoiseChangeZ;
    if (!change && z > 0) {
      const std::optional<NoiseId> next = Get(data, 2 * octave, dmax);
      if (next && next->alpha == id->alpha) {
        const double z_next = ChangeZ(*next, *previous);
        change = z_next > 0 && (z + z_next) / std::sqrt(2.0) > kNoiseChangeZ;
      }
    }
    held.push_back(change ? id->alpha : *previous);
  }
  return held[size_t(k)];
}

}  // namespace mocapnoise
