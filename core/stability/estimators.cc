// O(N)-per-tau Allan-family estimators. Formulas: docs/method.md §2 (NIST SP 1065 eqs. 11, 14,
// 25 and the Hadamard forms), all on phase points x with stride m.

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "mocapnoise/error.h"
#include "mocapnoise/stability.h"
#include "stability/fused.h"
#include "util/cpu_features.h"
#include "util/large_buffer.h"
#include "util/parallel.h"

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

PhaseData::PhaseData(std::span<const double> values, DataType type, double tau0_s, int threads)
    : type_(type), tau0_s_(tau0_s) {
  auto buffer = std::make_shared<util::LargeBuffer<double>>(values.size() + 1);
  std::copy(values.begin(), values.end(), buffer->data());
  x_ = std::shared_ptr<double[]>(buffer, buffer->data());
  Transform(values.size(), threads != 1);
}

PhaseData::PhaseData(std::vector<double>&& values, DataType type, double tau0_s, int threads)
    : type_(type), tau0_s_(tau0_s) {
  const size_t n = values.size();
  values.push_back(0.0);  // the extra phase point; no reallocation when capacity > n
  auto holder = std::make_shared<std::vector<double>>(std::move(values));
  x_ = std::shared_ptr<double[]>(holder, holder->data());
  Transform(n, threads != 1);
}

namespace {

// Frequency input, one pass: slot i holds y_i until read, then tau0 * sum_{j<i} (y_j - ref)
// (a gap contributes nothing). Returns the sum over [begin, end) and counts the gaps.
double ScanScalar(double* buf, size_t begin, size_t end, double start, double ref, double tau0,
                  std::vector<size_t>* gaps) {
  double acc = start;
  for (size_t i = begin; i < end; ++i) {
    const double y = buf[i];
    buf[i] = acc * tau0;
    if (std::isnan(y)) {
      gaps->push_back(i);
    } else {
      acc += y - ref;
    }
  }
  return acc - start;
}

double SumScalar(const double* buf, size_t begin, size_t end, double ref) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  size_t i = begin;
  for (; i + 4 <= end; i += 4) {
    s0 += std::isnan(buf[i]) ? 0.0 : buf[i] - ref;
    s1 += std::isnan(buf[i + 1]) ? 0.0 : buf[i + 1] - ref;
    s2 += std::isnan(buf[i + 2]) ? 0.0 : buf[i + 2] - ref;
    s3 += std::isnan(buf[i + 3]) ? 0.0 : buf[i + 3] - ref;
  }
  for (; i < end; ++i) s0 += std::isnan(buf[i]) ? 0.0 : buf[i] - ref;
  return (s0 + s1) + (s2 + s3);
}

#if defined(__x86_64__)
// The same scan with an in-register prefix sum of four values at a time: the running total
// then advances by one add per four samples instead of one per sample.
__attribute__((target("avx2"))) double ScanAvx2(double* buf, size_t begin, size_t end, double start,
                                                double ref, double tau0,
                                                std::vector<size_t>* gaps) {
  const __m256d zero = _mm256_setzero_pd(), vref = _mm256_set1_pd(ref), vt = _mm256_set1_pd(tau0);
  __m256d carry = _mm256_set1_pd(start);
  size_t i = begin;
  for (; i + 4 <= end; i += 4) {
    const __m256d v = _mm256_loadu_pd(buf + i);
    const __m256d nan = _mm256_cmp_pd(v, v, _CMP_UNORD_Q);
    if (const int mask = _mm256_movemask_pd(nan)) {
      for (int b = 0; b < 4; ++b) {
        if (mask & (1 << b)) gaps->push_back(i + size_t(b));
      }
    }
    const __m256d d = _mm256_blendv_pd(_mm256_sub_pd(v, vref), zero, nan);
    const __m256d p1 = _mm256_add_pd(d, _mm256_blend_pd(_mm256_permute4x64_pd(d, 0x90), zero, 0x1));
    const __m256d incl = _mm256_add_pd(p1, _mm256_permute2f128_pd(p1, p1, 0x08));
    _mm256_storeu_pd(buf + i, _mm256_mul_pd(_mm256_add_pd(carry, _mm256_sub_pd(incl, d)), vt));
    carry = _mm256_add_pd(carry, _mm256_permute4x64_pd(incl, 0xFF));
  }
  const double acc = _mm256_cvtsd_f64(carry);
  return ScanScalar(buf, i, end, acc, ref, tau0, gaps) + (acc - start);
}

bool HaveAvx2Scan() { return util::Cpu().avx2; }
#endif

double Scan(double* buf, size_t begin, size_t end, double start, double ref, double tau0,
            std::vector<size_t>* gaps) {
#if defined(__x86_64__)
  if (HaveAvx2Scan()) return ScanAvx2(buf, begin, end, start, ref, tau0, gaps);
#endif
  return ScanScalar(buf, begin, end, start, ref, tau0, gaps);
}

constexpr size_t kChains = 8;
constexpr size_t kChainsPerCall = 4;  // a compile-time count keeps the chains in registers

// Sums and valid counts of chains [first, first + 4) over segments of `seg` values.
void ChainSums(const double* buf, size_t n, size_t seg, size_t first, double* sums,
               int64_t* valid) {
  double s[kChainsPerCall] = {};
  int64_t v[kChainsPerCall] = {};
  for (size_t t = 0; t < seg; ++t) {
    for (size_t k = 0; k < kChainsPerCall; ++k) {
      const size_t i = (first + k) * seg + t;
      const double x = i < n ? buf[i] : std::numeric_limits<double>::quiet_NaN();
      const bool ok = !std::isnan(x);
      s[k] += ok ? x : 0.0;
      v[k] += ok;
    }
  }
  for (size_t k = 0; k < kChainsPerCall; ++k) {
    sums[first + k] = s[k];
    valid[first + k] = v[k];
  }
}

// first() and second() at once on two threads, or one after the other.
template <typename First, typename Second>
void BothHalves(bool two_threads, First first, Second second) {
  util::ParallelFor(2, two_threads ? 2 : 1, [&](size_t half) { half == 0 ? first() : second(); });
}

template <typename Body>
void TwoWay(size_t n, bool two_threads, Body body) {
  BothHalves(
      two_threads && n >= (size_t{1} << 20), [&] { body(0); }, [&] { body(kChainsPerCall); });
}

}  // namespace

// Turns the n values in x_ into phase points in place (frequency input: TransformFrequency).
void PhaseData::Transform(size_t n, bool two_threads) {
  if (!(tau0_s_ > 0) || !std::isfinite(tau0_s_)) {
    throw SpecError("PhaseData: tau0_s must be positive and finite");
  }
  if (type_ == DataType::kFrequency) {
    TransformFrequency(n, two_threads);
    return;
  }
  // Phase input: subtract the mean, summed in 8 interleaved chains (two threads for long
  // inputs) so the additions overlap.
  double* buf = x_.get();
  const size_t seg = (n + kChains - 1) / kChains;
  double chain[kChains] = {};
  int64_t valid[kChains] = {};
  TwoWay(n, two_threads, [&](size_t first) { ChainSums(buf, n, seg, first, chain, valid); });
  long double sum = 0;
  for (size_t c = 0; c < kChains; ++c) {
    sum += chain[c];
    valid_samples_ += valid[c];
  }
  has_gaps_ = valid_samples_ != int64_t(n);
  const double mean = valid_samples_ ? double(sum / valid_samples_) : 0.0;
  // Phase points; a NaN is replaced by the previous valid point so that sliding sums stay
  // finite (terms touching it are excluded anyway).
  point_gap_ = has_gaps_;
  if (has_gaps_) {
    bad_point_.assign(n, 0);
    bad_prefix_.assign(n + 1, 0);
  }
  double last = 0;
  for (size_t i = 0; i < n; ++i) {
    const bool gap = std::isnan(buf[i]);
    if (!gap) last = buf[i] - mean;
    buf[i] = last;
    if (has_gaps_) {
      bad_point_[i] = gap;
      bad_prefix_[i + 1] = bad_prefix_[i] + (gap ? 1 : 0);
    }
  }
  x_size_ = int64_t(n);
  span_shift_ = 1;
}

// Frequency input: X_k = tau0 * sum_{i<k} (y_i - ref), ref = the first valid sample (any
// constant gives the same differences; one near the data keeps X small). One pass: both halves
// are scanned at once, the second starting from the first half's sum, which both threads
// compute first (a read-only pass over a quarter each).
void PhaseData::TransformFrequency(size_t n, bool two_threads) {
  double* buf = x_.get();
  double ref = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isnan(buf[i])) {
      ref = buf[i];
      break;
    }
  }
  const double tau0 = tau0_s_;
  std::vector<size_t> gaps;
  double total = 0;  // sum of all (y - ref)
  if (n < (size_t{1} << 20)) {
    total = Scan(buf, 0, n, 0.0, ref, tau0, &gaps);
  } else {
    const size_t h = n / 2, q = h / 2;
    double s_lo = 0, s_hi = 0;
    BothHalves(
        two_threads, [&] { s_lo = SumScalar(buf, 0, q, ref); },
        [&] { s_hi = SumScalar(buf, q, h, ref); });
    const double first_half = s_lo + s_hi;
    std::vector<size_t> gaps_hi;
    double second_half = 0;
    BothHalves(
        two_threads, [&] { Scan(buf, 0, h, 0.0, ref, tau0, &gaps); },
        [&] { second_half = Scan(buf, h, n, first_half, ref, tau0, &gaps_hi); });
    gaps.insert(gaps.end(), gaps_hi.begin(), gaps_hi.end());
    total = first_half + second_half;
  }
  valid_samples_ = int64_t(n) - int64_t(gaps.size());
  has_gaps_ = !gaps.empty();
  buf[n] = total * tau0;
  x_size_ = int64_t(n + 1);
  span_shift_ = 0;
  if (has_gaps_) {
    bad_prefix_.assign(n + 1, 0);
    for (size_t g : gaps) bad_prefix_[g + 1] = 1;
    for (size_t i = 0; i < n; ++i) bad_prefix_[i + 1] += bad_prefix_[i];
  }
}

namespace {

// Sum of squared second (order 2) or third (order 3) differences at lag m, stride `stride`.
template <int kOrder>
VarianceEstimate DifferenceSum(const PhaseData& data, int64_t m, int64_t stride) {
  const std::span<const double> x = data.x();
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
  const std::span<const double> x = data.x();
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
// The extended sequence (and its gap table) is built once per curve.
struct ExtendedPhase {
  int64_t n = 0, off = 0;
  util::LargeBuffer<double> ext;  // ext(i) for i in [-(n-2), 2n-3], stored at i + off
  std::vector<uint32_t> bad;      // prefix over ext points (phase gaps) or intervals (freq gaps)
  bool gaps = false, point_gaps = false;

  explicit ExtendedPhase(const PhaseData& data) {
    const std::span<const double> x = data.x();
    n = int64_t(x.size());
    if (n < 3) return;
    off = n - 2;
    ext.Allocate(size_t(3 * n - 4));
    for (int64_t i = -off; i <= 2 * n - 3; ++i) {
      int64_t s = Source(i);
      ext[size_t(i + off)] = i < 0 ? 2 * x[0] - x[s] : i > n - 1 ? 2 * x[n - 1] - x[s] : x[s];
    }
    gaps = data.has_gaps();
    point_gaps = data.point_gaps();
    if (!gaps) return;
    bad.assign(ext.size() + 1, 0);
    for (int64_t k = -off; k <= 2 * n - 3; ++k) {
      bool b;
      if (point_gaps) {
        int64_t s = Source(k);
        b = !data.PointOk(s) || (k < 0 && !data.PointOk(0)) || (k > n - 1 && !data.PointOk(n - 1));
      } else {
        // Interval between ext(k) and ext(k+1) maps to one original interval.
        int64_t a = Source(k), c = Source(std::min(k + 1, 2 * n - 3));
        int64_t lo = std::min(a, c);
        b = k < 2 * n - 3 && !data.SpanOk(lo, lo + 1);
      }
      bad[size_t(k + off + 1)] = bad[size_t(k + off)] + (b ? 1 : 0);
    }
  }
  int64_t Source(int64_t i) const {
    if (i < 0) return -i;
    if (i > n - 1) return 2 * (n - 1) - i;
    return i;
  }
  // Terms i = 1 .. n-2 start (as second differences at lag m) at ext index i - m + off.
  int64_t TermBegin(int64_t m) const { return 1 - m + off; }
  int64_t TermEnd(int64_t m) const { return n - 1 - m + off; }

  VarianceEstimate Sum(int64_t m) const {
    VarianceEstimate out;
    if (n < 3 || m > n - 2) return out;
    double sum = 0;
    int64_t terms = 0;
    for (int64_t i = 1; i <= n - 2; ++i) {
      const double* e = ext.data() + (i + off);
      if (gaps) {
        size_t a = size_t(i - m + off), b = size_t(i + m + off);
        bool ok;
        if (point_gaps) {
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
};

// sigma^2 from a sum of squared differences (SP 1065 normalisations).
VarianceEstimate Normalize(Estimator e, int64_t m, double tau0, VarianceEstimate s) {
  if (s.terms == 0) return {0, 0};
  const double md = double(m);
  double norm;
  switch (e) {
    case Estimator::kHdev:
    case Estimator::kOhdev:
      norm = 6 * md * md * tau0 * tau0;
      break;
    case Estimator::kMdev:
    case Estimator::kTdev:
      norm = 2 * md * md * md * md * tau0 * tau0;
      break;
    default:
      norm = 2 * md * md * tau0 * tau0;
  }
  s.variance /= norm * double(s.terms);
  if (e == Estimator::kTdev) {
    // TVAR = tau^2 MVAR / 3 (SP 1065 eq. 15).
    const double tau = md * tau0;
    s.variance *= tau * tau / 3.0;
  }
  return s;
}

}  // namespace

VarianceEstimate EstimateVariance(const PhaseData& data, Estimator e, int64_t m) {
  if (m < 1) throw SpecError("EstimateVariance: m must be >= 1");
  VarianceEstimate s;
  switch (e) {
    case Estimator::kAdev:
      s = DifferenceSum<2>(data, m, m);
      break;
    case Estimator::kOadev:
      s = DifferenceSum<2>(data, m, 1);
      break;
    case Estimator::kHdev:
      s = DifferenceSum<3>(data, m, m);
      break;
    case Estimator::kOhdev:
      s = DifferenceSum<3>(data, m, 1);
      break;
    case Estimator::kMdev:
    case Estimator::kTdev:
      s = ModifiedSum(data, m);
      break;
    case Estimator::kTotdev:
      s = ExtendedPhase(data).Sum(m);
      break;
  }
  return Normalize(e, m, data.tau0_s(), s);
}

std::vector<VarianceEstimate> EstimateVariances(const PhaseData& data, Estimator e,
                                                std::span<const int64_t> factors, int threads) {
  using stability_internal::FusedTau;
  for (int64_t m : factors) {
    if (m < 1) throw SpecError("EstimateVariances: m must be >= 1");
  }
  const int64_t n = data.phase_points();
  const double tau0 = data.tau0_s();
  std::vector<VarianceEstimate> out(factors.size());
  std::vector<double> sums(factors.size(), 0.0);
  std::vector<int64_t> terms(factors.size(), 0);
  auto finish = [&] {
    for (size_t k = 0; k < factors.size(); ++k) {
      out[k] = Normalize(e, factors[k], tau0, {sums[k], terms[k]});
    }
    return out;
  };
  switch (e) {
    case Estimator::kOadev:
    case Estimator::kOhdev: {
      if (data.point_gaps()) break;
      const int order = e == Estimator::kOadev ? 2 : 3;
      std::vector<FusedTau> taus;
      for (int64_t m : factors) taus.push_back({m, 0, std::max<int64_t>(0, n - order * m)});
      stability_internal::FusedDifferenceSums(data.x().data(), order, taus,
                                              data.interval_gap_prefix(), sums, terms, threads);
      return finish();
    }
    case Estimator::kMdev:
    case Estimator::kTdev: {
      if (data.has_gaps()) break;
      std::vector<int64_t> ms;
      for (int64_t m : factors) ms.push_back(n >= 3 * m + 1 ? m : 0);
      std::vector<int64_t> usable;
      for (int64_t m : ms) {
        if (m) usable.push_back(m);
      }
      std::vector<double> usable_sums(usable.size());
      stability_internal::FusedModifiedSums(data.x().data(), n, usable, usable_sums, threads);
      for (size_t k = 0, u = 0; k < factors.size(); ++k) {
        if (!ms[k]) continue;
        sums[k] = usable_sums[u++];
        terms[k] = n - 3 * factors[k] + 1;
      }
      return finish();
    }
    case Estimator::kTotdev: {
      ExtendedPhase ext(data);
      if (ext.gaps || n < 3) {
        for (size_t k = 0; k < factors.size(); ++k)
          out[k] = Normalize(e, factors[k], tau0, ext.Sum(factors[k]));
        return out;
      }
      std::vector<FusedTau> taus;
      std::vector<size_t> index;
      for (size_t k = 0; k < factors.size(); ++k) {
        if (factors[k] > n - 2) continue;
        taus.push_back({factors[k], ext.TermBegin(factors[k]), ext.TermEnd(factors[k])});
        index.push_back(k);
      }
      std::vector<double> s(taus.size());
      std::vector<int64_t> c(taus.size());
      stability_internal::FusedDifferenceSums(ext.ext.data(), 2, taus, nullptr, s, c, threads);
      for (size_t u = 0; u < index.size(); ++u) {
        sums[index[u]] = s[u];
        terms[index[u]] = c[u];
      }
      return finish();
    }
    default:
      break;
  }
  for (size_t k = 0; k < factors.size(); ++k) out[k] = EstimateVariance(data, e, factors[k]);
  return out;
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
