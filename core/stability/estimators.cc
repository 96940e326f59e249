// O(N)-per-tau Allan-family estimators. Formulas: METHOD.md §2 (NIST SP 1065 eqs. 11, 14,
// 25 and the Hadamard forms), all on phase points x with stride m.

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "mocapnoise/stability.h"

namespace mocapnoise {

std::string_view EstimatorName(Estimator e) {
  switch (e) {
    case Estimator::kAdev:
      return "adev";
    case Estimator::kOadev:
      return "oadev";
    case Estimator::kMdev:
      return "mdev";
    case Estimator::kTdev:
      return "tdev";
    case Estimator::kHdev:
      return "hdev";
    case Estimator::kOhdev:
      return "ohdev";
    case Estimator::kTotdev:
      return "totdev";
  }
  return "?";
}

std::optional<Estimator> ParseEstimator(std::string_view n) {
  for (Estimator e : {Estimator::kAdev, Estimator::kOadev, Estimator::kMdev, Estimator::kTdev,
                      Estimator::kHdev, Estimator::kOhdev, Estimator::kTotdev}) {
    if (EstimatorName(e) == n) return e;
  }
  return std::nullopt;
}

std::string_view DataTypeName(DataType t) { return t == DataType::kPhase ? "phase" : "freq"; }

PhaseData::PhaseData(std::span<const double> values, DataType type, double tau0_s)
    : type_(type), tau0_s_(tau0_s) {
  if (!(tau0_s > 0) || !std::isfinite(tau0_s)) {
    throw std::invalid_argument("PhaseData: tau0_s must be positive and finite");
  }
  const size_t n = values.size();
  long double sum = 0;
  for (double v : values) {
    if (std::isnan(v)) {
      has_gaps_ = true;
    } else {
      sum += v;
      ++valid_samples_;
    }
  }
  const double mean = valid_samples_ ? double(sum / valid_samples_) : 0.0;
  if (type == DataType::kFrequency) {
    // X_k = tau0 * sum_{i<k} (y_i - mean); a gap sample contributes nothing, and the
    // interval it occupies is marked so no term spans it.
    x_.resize(n + 1);
    long double acc = 0;
    x_[0] = 0;
    if (has_gaps_) bad_prefix_.assign(n + 1, 0);
    for (size_t i = 0; i < n; ++i) {
      bool gap = std::isnan(values[i]);
      if (!gap) acc += values[i] - mean;
      x_[i + 1] = double(acc * tau0_s);
      if (has_gaps_) bad_prefix_[i + 1] = bad_prefix_[i] + (gap ? 1 : 0);
    }
    span_shift_ = 0;
  } else {
    // Phase points; a NaN is replaced by the previous valid point so that sliding sums stay
    // finite (terms touching it are excluded anyway).
    x_.resize(n);
    point_gap_ = has_gaps_;
    if (has_gaps_) {
      bad_point_.assign(n, 0);
      bad_prefix_.assign(n + 1, 0);
    }
    double last = mean;
    for (size_t i = 0; i < n; ++i) {
      bool gap = std::isnan(values[i]);
      if (!gap) last = values[i] - mean;
      x_[i] = last;
      if (has_gaps_) {
        bad_point_[i] = gap;
        bad_prefix_[i + 1] = bad_prefix_[i] + (gap ? 1 : 0);
      }
    }
    span_shift_ = 1;
  }
}

namespace {

// Sum of squared second (order 2) or third (order 3) differences at lag m, stride `stride`.
template <int kOrder>
VarianceEstimate DifferenceSum(const PhaseData& data, int64_t m, int64_t stride) {
  const std::vector<double>& x = data.x();
  const int64_t n = int64_t(x.size());
  const int64_t span = kOrder * m;
  VarianceEstimate out;
  if (n <= span) return out;
  const double* p = x.data();
  double sum = 0;
  int64_t terms = 0;
  const int64_t last = n - span;  // i in [0, last)
  auto term = [&](int64_t i) {
    if constexpr (kOrder == 2) {
      return p[i + 2 * m] - 2 * p[i + m] + p[i];
    } else {
      return p[i + 3 * m] - 3 * p[i + 2 * m] + 3 * p[i + m] - p[i];
    }
  };
  if (!data.has_gaps()) {
    if (stride == 1) {
      for (int64_t i = 0; i < last; ++i) {
        double d = term(i);
        sum += d * d;
      }
      terms = last;
    } else {
      for (int64_t i = 0; i < last; i += stride, ++terms) {
        double d = term(i);
        sum += d * d;
      }
    }
  } else if (data.point_gaps()) {
    for (int64_t i = 0; i < last; i += stride) {
      bool ok = data.PointOk(i) && data.PointOk(i + m) && data.PointOk(i + 2 * m) &&
                (kOrder == 2 || data.PointOk(i + 3 * m));
      if (!ok) continue;
      double d = term(i);
      sum += d * d;
      ++terms;
    }
  } else {
    for (int64_t i = 0; i < last; i += stride) {
      if (!data.SpanOk(i, i + span)) continue;
      double d = term(i);
      sum += d * d;
      ++terms;
    }
  }
  out.variance = sum;
  out.terms = terms;
  return out;
}

// Modified Allan: v_j = sum_{i=j}^{j+m-1} (x_{i+2m} - 2x_{i+m} + x_i), slid in O(1) per j
// with a compensated (Kahan) update; SP 1065 eq. 14.
VarianceEstimate ModifiedSum(const PhaseData& data, int64_t m) {
  const std::vector<double>& x = data.x();
  const int64_t n = int64_t(x.size());
  VarianceEstimate out;
  if (n < 3 * m + 1) return out;
  const double* p = x.data();
  double v = 0, comp = 0;
  for (int64_t i = 0; i < m; ++i) v += p[i + 2 * m] - 2 * p[i + m] + p[i];
  const int64_t count = n - 3 * m + 1;  // j in [0, count)
  double sum = 0;
  int64_t terms = 0;
  const bool gaps = data.has_gaps();
  for (int64_t j = 0;; ++j) {
    // Window of v_j uses points j .. j+3m-1.
    if (!gaps || data.SpanOk(j, j + 3 * m - 1)) {
      sum += v * v;
      ++terms;
    }
    if (j + 1 >= count) break;
    double d = p[j + 3 * m] - 3 * p[j + 2 * m] + 3 * p[j + m] - p[j];
    double yk = d - comp;
    double t = v + yk;
    comp = (t - v) - yk;
    v = t;
  }
  out.variance = sum;
  out.terms = terms;
  return out;
}

// Total variance (SP 1065 eq. 25): phase reflected about both ends, N_x - 2 terms for all m.
VarianceEstimate TotalSum(const PhaseData& data, int64_t m) {
  const std::vector<double>& x = data.x();
  const int64_t n = int64_t(x.size());
  VarianceEstimate out;
  if (n < 3 || m > n - 2) return out;
  // ext(i) for i in [-(n-2), 2n-3], stored at i + (n-2).
  const int64_t off = n - 2;
  std::vector<double> ext(size_t(3 * n - 4));
  auto source = [&](int64_t i) -> int64_t {
    if (i < 0) return -i;
    if (i > n - 1) return 2 * (n - 1) - i;
    return i;
  };
  for (int64_t i = -off; i <= 2 * n - 3; ++i) {
    int64_t s = source(i);
    ext[size_t(i + off)] = i < 0 ? 2 * x[0] - x[s] : i > n - 1 ? 2 * x[n - 1] - x[s] : x[s];
  }
  const bool gaps = data.has_gaps();
  std::vector<uint32_t> bad;  // prefix over ext points (phase) or ext intervals (frequency)
  if (gaps) {
    bad.assign(ext.size() + 1, 0);
    for (int64_t k = -off; k <= 2 * n - 3; ++k) {
      bool b;
      if (data.point_gaps()) {
        int64_t s = source(k);
        b = !data.PointOk(s) || (k < 0 && !data.PointOk(0)) || (k > n - 1 && !data.PointOk(n - 1));
      } else {
        // Interval between ext(k) and ext(k+1) maps to one original interval.
        int64_t a = source(k), c = source(std::min(k + 1, 2 * n - 3));
        int64_t lo = std::min(a, c);
        b = k < 2 * n - 3 && !data.SpanOk(lo, lo + 1);
      }
      bad[size_t(k + off + 1)] = bad[size_t(k + off)] + (b ? 1 : 0);
    }
  }
  double sum = 0;
  int64_t terms = 0;
  for (int64_t i = 1; i <= n - 2; ++i) {
    const double* e = ext.data() + (i + off);
    if (gaps) {
      size_t a = size_t(i - m + off), b = size_t(i + m + off);
      bool ok;
      if (data.point_gaps()) {
        ok = bad[a + 1] == bad[a] && bad[size_t(i + off) + 1] == bad[size_t(i + off)] &&
             bad[b + 1] == bad[b];
      } else {
        ok = bad[b] == bad[a];  // intervals a .. b-1
      }
      if (!ok) continue;
    }
    double d = e[-m] - 2 * e[0] + e[m];
    sum += d * d;
    ++terms;
  }
  out.variance = sum;
  out.terms = terms;
  return out;
}

}  // namespace

VarianceEstimate EstimateVariance(const PhaseData& data, Estimator e, int64_t m) {
  if (m < 1) throw std::invalid_argument("EstimateVariance: m must be >= 1");
  const double tau0 = data.tau0_s();
  const double md = double(m);
  VarianceEstimate s;
  double norm = 0;
  switch (e) {
    case Estimator::kAdev:
      s = DifferenceSum<2>(data, m, m);
      norm = 2 * md * md * tau0 * tau0;
      break;
    case Estimator::kOadev:
      s = DifferenceSum<2>(data, m, 1);
      norm = 2 * md * md * tau0 * tau0;
      break;
    case Estimator::kHdev:
      s = DifferenceSum<3>(data, m, m);
      norm = 6 * md * md * tau0 * tau0;
      break;
    case Estimator::kOhdev:
      s = DifferenceSum<3>(data, m, 1);
      norm = 6 * md * md * tau0 * tau0;
      break;
    case Estimator::kMdev:
    case Estimator::kTdev:
      s = ModifiedSum(data, m);
      norm = 2 * md * md * md * md * tau0 * tau0;
      break;
    case Estimator::kTotdev:
      s = TotalSum(data, m);
      norm = 2 * md * md * tau0 * tau0;
      break;
  }
  if (s.terms == 0) return {0, 0};
  s.variance /= norm * double(s.terms);
  if (e == Estimator::kTdev) {
    // TVAR = tau^2 MVAR / 3 (SP 1065 eq. 15).
    const double tau = md * tau0;
    s.variance *= tau * tau / 3.0;
  }
  return s;
}

int64_t MaxAveragingFactor(Estimator e, int64_t nx) {
  switch (e) {
    case Estimator::kAdev:
    case Estimator::kHdev:
      return nx / 5;
    case Estimator::kTotdev:
      return nx / 2;
    default:
      return nx / 4;
  }
}

}  // namespace mocapnoise
