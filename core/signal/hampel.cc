// Hampel filter, MATLAB semantics (docs/method.md §6). The window is kept sorted (one shift
// per step, its two ends found by a two-level search of packed compares, or for windows over
// kTwoLevelMax values by interleaved branch-free binary searches, one step ahead so that the
// search overlaps the previous step's shift); the MAD is the median
// of two sorted runs around the median (elements below it read backwards, those above read
// forwards): the k-th of two sorted runs, found by moving the previous sample's split between the
// runs (the split moves by a few places per step) instead of searching for it anew. Most
// samples need no MAD: a lower bound from two order statistics (MadLowerBound) already puts
// them within the threshold.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "mocapnoise/error.h"
#include "mocapnoise/signal.h"

namespace mocapnoise {
namespace {

constexpr double kMadToSigma = 1.482602218505602;  // 1 / (sqrt(2) erfinv(1/2))

// Branch-free lower_bound (kUpper: upper_bound) as a narrowing [base, base + n] that holds the
// answer. A four-way step compares three probes loaded together, so the chain of dependent
// loads is half as long as a halving search's; then halving steps for the last three.
template <bool kUpper>
bool Below(double v, double x) {
  return kUpper ? v <= x : v < x;
}

// The four-way step's advance, q times the probes below x, by masks: a multiply would add its
// latency to every step of the chain of dependent loads.
inline size_t Step(size_t q, bool c1, bool c2, bool c3) {
  return (q & (size_t{0} - size_t(c1))) + (q & (size_t{0} - size_t(c2))) +
         (q & (size_t{0} - size_t(c3)));
}

template <bool kUpper>
size_t Bound(const double* v, size_t n, double x) {
  if (n == 0) return 0;
  const double* base = v;
  while (n >= 4) {
    const size_t q = n / 4;
    base += Step(q, Below<kUpper>(base[q], x), Below<kUpper>(base[2 * q], x),
                 Below<kUpper>(base[3 * q], x));
    n -= 3 * q;
  }
  while (n > 1) {
    const size_t half = n / 2;
    base += Below<kUpper>(base[half], x) ? half : 0;
    n -= half;
  }
  return size_t(base - v) + (Below<kUpper>(*base, x) ? 1 : 0);
}

// lower_bound(a) and upper_bound(b) at once: the two searches interleaved (the steps of
// Bound), so that their chains of dependent loads overlap.
void BoundPair(const double* v, size_t n, double a, double b, size_t* lower_a, size_t* upper_b) {
  if (n == 0) {
    *lower_a = *upper_b = 0;
    return;
  }
  const double *base_a = v, *base_b = v;
  while (n >= 4) {
    const size_t q = n / 4;
    base_a += Step(q, Below<false>(base_a[q], a), Below<false>(base_a[2 * q], a),
                   Below<false>(base_a[3 * q], a));
    base_b += Step(q, Below<true>(base_b[q], b), Below<true>(base_b[2 * q], b),
                   Below<true>(base_b[3 * q], b));
    n -= 3 * q;
  }
  while (n > 1) {
    const size_t half = n / 2;
    base_a += Below<false>(base_a[half], a) ? half : 0;
    base_b += Below<true>(base_b[half], b) ? half : 0;
    n -= half;
  }
  *lower_a = size_t(base_a - v) + (Below<false>(*base_a, a) ? 1 : 0);
  *upper_b = size_t(base_b - v) + (Below<true>(*base_b, b) ? 1 : 0);
}

// Two lanes of doubles and of their comparison masks (-1 where true), as GCC and Clang vector
// extensions: packed compares on any target.
using Lanes = double __attribute__((vector_size(16)));
using MaskLanes = int64_t __attribute__((vector_size(16)));

constexpr size_t kSegment = 16;       // values per segment of the two-level search
constexpr size_t kTwoLevelMax = 512;  // window sizes searched in two levels

// How many of the kSegment values at v are below x (kUpper: not above x).
template <bool kUpper>
size_t CountInSegment(const double* v, double x) {
  MaskLanes a = {0, 0}, b = {0, 0};
  for (size_t t = 0; t < kSegment; t += 4) {
    Lanes p, q;
    std::memcpy(&p, v + t, sizeof p);
    std::memcpy(&q, v + t + 2, sizeof q);
    if constexpr (kUpper) {
      a += p <= x;
      b += q <= x;
    } else {
      a += p < x;
      b += q < x;
    }
  }
  const MaskLanes s = a + b;
  return size_t(-(s[0] + s[1]));
}

// lower_bound(a) and upper_bound(b) in the sorted v[0 .. n), n <= kTwoLevelMax, padded with
// +inf to a whole segment past the last one begun: the segment from the count of segments
// whose last value is below (not above) the key, then the place in that segment by a packed
// count. Independent loads and compares instead of a chain of dependent ones.
void TwoLevelBoundPair(const double* v, size_t n, double a, double b, size_t* lower_a,
                       size_t* upper_b) {
  const size_t segments = (n + kSegment - 1) / kSegment;
  size_t sa = 0, sb = 0;
  for (size_t t = 0; t < segments; ++t) {
    const double last = v[kSegment * t + kSegment - 1];
    sa += size_t(last < a);
    sb += size_t(last <= b);
  }
  // The padding counts for b = +inf only; min() puts that at n.
  *lower_a = kSegment * sa + CountInSegment<false>(v + kSegment * sa, a);
  *upper_b = std::min(n, kSegment * sb + CountInSegment<true>(v + kSegment * sb, b));
}

// The sorted non-NaN values of the current window, followed by +inf up to capacity (a whole
// segment past the window's last).
class SortedWindow {
 public:
  explicit SortedWindow(size_t max_size)
      : v_((max_size + 2 * kSegment) / kSegment * kSegment,
           std::numeric_limits<double>::infinity()),
        two_level_(max_size <= kTwoLevelMax) {}
  size_t size() const { return n_; }
  const double* data() const { return v_.data(); }
  double operator[](size_t i) const { return v_[i]; }

  void Add(double x) {
    if (std::isnan(x)) return;
    ahead_ = false;
    const size_t j = Bound<true>(v_.data(), n_, x);
    std::copy_backward(v_.begin() + ptrdiff_t(j), v_.begin() + ptrdiff_t(n_),
                       v_.begin() + ptrdiff_t(n_) + 1);
    v_[j] = x;
    ++n_;
  }
  void Remove(double x) {
    if (std::isnan(x)) return;
    ahead_ = false;
    const size_t i = Bound<false>(v_.data(), n_, x);
    std::copy(v_.begin() + ptrdiff_t(i) + 1, v_.begin() + ptrdiff_t(n_), v_.begin() + ptrdiff_t(i));
    v_[--n_] = std::numeric_limits<double>::infinity();
  }
  // One shift instead of an erase and an insert: only the elements between the two positions
  // move (about w/3 for stationary data instead of w). When the next step replaces next_old
  // by next_new (`next`), that step's places are found here already, in the window before
  // this step's shift, so that the search and the shift overlap: the counts below and not
  // above a value change by the one value that left (old_v) and the one that came (new_v).
  void Replace(double old_v, double new_v, bool next = false, double next_old = 0,
               double next_new = 0) {
    if (std::isnan(old_v) || std::isnan(new_v)) {
      Remove(old_v);
      Add(new_v);
      return;
    }
    size_t i = 0, j = 0;
    if (ahead_ && ahead_old_ == old_v && ahead_new_ == new_v) {
      i = ahead_i_;
      j = ahead_j_;
    } else {
      Find(old_v, new_v, &i, &j);
    }
    ahead_ = next && !std::isnan(next_old) && !std::isnan(next_new);
    if (ahead_) {
      Find(next_old, next_new, &ahead_i_, &ahead_j_);
      ahead_i_ = ahead_i_ - size_t(old_v < next_old) + size_t(new_v < next_old);
      ahead_j_ = ahead_j_ - size_t(old_v <= next_new) + size_t(new_v <= next_new);
      ahead_old_ = next_old;
      ahead_new_ = next_new;
    }
    if (j > i) {
      std::copy(v_.begin() + ptrdiff_t(i) + 1, v_.begin() + ptrdiff_t(j),
                v_.begin() + ptrdiff_t(i));
      v_[j - 1] = new_v;
    } else {
      std::copy_backward(v_.begin() + ptrdiff_t(j), v_.begin() + ptrdiff_t(i),
                         v_.begin() + ptrdiff_t(i) + 1);
      v_[j] = new_v;
    }
  }

 private:
  // lower_bound(a) and upper_bound(b).
  void Find(double a, double b, size_t* lower_a, size_t* upper_b) const {
    if (two_level_) {
      TwoLevelBoundPair(v_.data(), n_, a, b, lower_a, upper_b);
    } else {
      BoundPair(v_.data(), n_, a, b, lower_a, upper_b);
    }
  }

  std::vector<double> v_;
  size_t n_ = 0;
  bool two_level_;
  // The next Replace's places, for ahead_old_ and ahead_new_, when ahead_.
  bool ahead_ = false;
  size_t ahead_i_ = 0, ahead_j_ = 0;
  double ahead_old_ = 0, ahead_new_ = 0;
};

// lower_bound(med) in the sorted window: the median's own place or a few ties below it.
size_t MedianPosition(const SortedWindow& w, double med) {
  size_t q = w.size() / 2;
  if (!(w[q] >= med)) return Bound<false>(w.data(), w.size(), med);
  for (int steps = 0; q > 0 && w[q - 1] >= med; ++steps) {
    if (steps == 8) return Bound<false>(w.data(), q, med);
    --q;
  }
  return q;
}

// A lower bound on the MAD of the sorted window around its (finite) median m, from two of its
// values. The MAD (for an even window, the lower of the two middle distances, which the mean
// of the two is not below) is the r-th smallest distance, r = (w - 1) / 2 + 1 or w / 2. The
// distances fall then rise along the sorted window, so the r smallest are a run of r
// neighbours; a run either starts at or before u, or ends at or after u + r. Their largest
// distance, the MAD, is thus at least min(m - w[u], w[u + r] - m), each clamped at 0 (the
// same floating-point expressions as the exact distances, so rounding keeps the order).
// u = (w - r) / 2 puts both near the quartiles, where the MAD itself lies for symmetric data.
double MadLowerBound(const SortedWindow& win, double m) {
  const size_t w = win.size();
  const size_t r = w % 2 ? w / 2 + 1 : w / 2;
  const size_t u = (w - r) / 2;
  return std::max(0.0, std::min(m - win[u], win[u + r] - m));
}

// The distances |w - m| as two ascending runs around p = lower_bound(m): A(i) = m - w[p-1-i]
// (i < p) and B(j) = w[p+j] - m (j < n - p). Taking the k + 1 smallest means i from A and
// k + 1 - i from B, with i the first in [lo, hi] where "the next A is below the last taken B"
// fails; that test is monotone in i, so walking from any start finds the same i as a search.
class MadSplit {
 public:
  // The (k+1)-th smallest distance (0-based k), and when `next` the (k+2)-th as well.
  double Kth(const SortedWindow& w, size_t p, double m, size_t k, double* next) {
    const size_t na = p, nb = w.size() - p;
    auto A = [&](size_t i) { return m - w[p - 1 - i]; };
    auto B = [&](size_t j) { return w[p + j] - m; };
    auto more_a = [&](size_t i) { return i < na && k + 1 - i > 0 && A(i) < B(k - i); };
    const size_t lo = k + 1 > nb ? k + 1 - nb : 0, hi = std::min(k + 1, na);
    size_t i = std::clamp(i_, lo, hi);
    if (more_a(i)) {
      while (more_a(++i)) {
      }
    } else {
      while (i > lo && !more_a(i - 1)) --i;
    }
    i_ = i;
    const size_t j = k + 1 - i;
    if (next) {
      const double inf = std::numeric_limits<double>::infinity();
      *next = std::min(i < na ? A(i) : inf, j < nb ? B(j) : inf);
    }
    return std::max(i > 0 ? A(i - 1) : -1.0, j > 0 ? B(j - 1) : -1.0);
  }

 private:
  size_t i_ = 0;  // the previous split
};

}  // namespace

bool HampelOptions::IsValid(std::string* error) const {
  if (!enabled) return true;
  if (!(window_s > 0) || !std::isfinite(window_s)) {
    if (error) *error = "Hampel window must be a positive number of seconds";
    return false;
  }
  if (!(nsigma > 0) || !std::isfinite(nsigma)) {
    if (error) *error = "Hampel n-sigma must be positive";
    return false;
  }
  if (!(sigma_floor >= 0) || !std::isfinite(sigma_floor)) {
    if (error) *error = "Hampel sigma floor must be >= 0";
    return false;
  }
  return true;
}

double SmallestStep(std::span<const double> values) {
  double step = 0;
  double previous = std::numeric_limits<double>::quiet_NaN();
  for (double v : values) {
    if (std::isnan(v)) continue;
    // Steps below 1e-6 of the values are rounding (float32 storage, decimal text), not the
    // data's resolution. NaN d (the first value) fails the test.
    const double d = std::abs(v - previous);
    const double rounding = 1e-6 * std::max(std::abs(v), std::abs(previous));
    if (d > rounding && (step == 0 || d < step)) step = d;
    previous = v;
  }
  return step;
}

double MarkersSmallestStep(const std::vector<MarkerTrack>& markers) {
  double q = 0;
  for (const MarkerTrack& m : markers) {
    for (const std::vector<double>* v : {&m.x, &m.y, &m.z}) {
      const double step = SmallestStep(*v);
      if (step > 0 && (q == 0 || step < q)) q = step;
    }
  }
  return q;
}

int64_t HampelHalfWindow(double rate_hz, int64_t n, const HampelOptions& opt) {
  // At least MATLAB's default half-window of 3 samples: a 1 s window on 1 Hz data (Stable32
  // series) would otherwise judge each sample by its two neighbours.
  // Capped at the series length: a wider window sees the same samples, and a declared rate of
  // 1e12 Hz must not size a buffer from the rate.
  const double wanted = std::min(opt.window_s * rate_hz, 1e15);
  return std::max<int64_t>(3, std::min<int64_t>(std::llround(wanted), n));
}

int64_t HampelFilter(std::vector<double>& x, double rate_hz, const HampelOptions& opt,
                     std::vector<int64_t>* replaced_at) {
  if (!opt.enabled) return 0;
  std::string error;
  if (!opt.IsValid(&error)) throw SpecError(error);
  const int64_t n = int64_t(x.size());
  const int64_t k = HampelHalfWindow(rate_hz, n, opt);
  SortedWindow win(size_t(2 * k + 1));
  MadSplit split;
  // Windows read original values; x[i] is overwritten at step i, so the originals of the last
  // k + 1 positions (the ones still leaving the window) are kept in a ring instead of a copy
  // of the whole channel. ring[slot] holds x[i - k - 1] when step i reads it.
  std::vector<double> ring(static_cast<size_t>(k + 1));
  size_t slot = 0;
  for (int64_t i = 0; i <= std::min(k, n - 1); ++i) win.Add(x[size_t(i)]);
  int64_t replaced = 0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int64_t i = 0; i < n; ++i) {
    if (i > 0) {
      const bool enter = i + k < n, leave = i - k - 1 >= 0;
      if (enter && leave) {
        // The next step replaces too while its entering sample exists.
        const bool next = i + 1 + k < n;
        win.Replace(ring[slot], x[size_t(i + k)], next, ring[slot == size_t(k) ? 0 : slot + 1],
                    next ? x[size_t(i + 1 + k)] : 0.0);
      } else if (enter) {
        win.Add(x[size_t(i + k)]);
      } else if (leave) {
        win.Remove(ring[slot]);
      }
    }
    const double v = x[size_t(i)];
    ring[slot] = v;
    slot = slot == size_t(k) ? 0 : slot + 1;
    if (std::isnan(v) || win.size() < 3) continue;
    const size_t w = win.size();
    const double med = w % 2 ? win[w / 2] : 0.5 * (win[w / 2 - 1] + win[w / 2]);
    const double dev = std::abs(v - med);
    // Most samples are decided by a lower bound on the MAD read from two order statistics
    // (MadLowerBound): the threshold is monotone in the MAD, so a sample within the bound's
    // threshold is within the exact one, and the floor's threshold (nsigma * sigma_floor) is
    // never above it. Only the rest (outliers, samples near the threshold, and an infinite
    // median, whose NaN bound fails the test) need the exact MAD. One test for both, rarely
    // failed, instead of the floor's own (a coin toss for noise near the floor).
    const double mad_at_least = std::isfinite(med) ? MadLowerBound(win, med) : nan;
    if (dev <= opt.nsigma * std::max(kMadToSigma * mad_at_least, opt.sigma_floor)) continue;
    const size_t p = MedianPosition(win, med);
    double mad;
    if (w % 2) {
      mad = split.Kth(win, p, med, w / 2, nullptr);
    } else {
      double upper = 0;
      const double lower = split.Kth(win, p, med, w / 2 - 1, &upper);
      mad = 0.5 * (lower + upper);
    }
    const double sigma = std::max(kMadToSigma * mad, opt.sigma_floor);
    if (dev > opt.nsigma * sigma) {
      x[size_t(i)] = med;
      ++replaced;
      if (replaced_at) replaced_at->push_back(i);
    }
  }
  return replaced;
}

}  // namespace mocapnoise
