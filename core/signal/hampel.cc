// Hampel filter, MATLAB semantics (docs/method.md §6). The window is kept sorted (binary-search
// insert and erase); the MAD is the median of two sorted runs around the median (elements
// below it read backwards, those above read forwards), found by a k-th-of-two-sorted-arrays
// search in O(log w).

#include <algorithm>
#include <cmath>
#include <limits>

#include "mocapnoise/error.h"
#include "mocapnoise/signal.h"

namespace mocapnoise {
namespace {

constexpr double kMadToSigma = 1.482602218505602;  // 1 / (sqrt(2) erfinv(1/2))

// k-th smallest (0-based) of the union of A(i) = m - w[p-1-i] (i < p) and
// B(j) = w[p+j] - m (j < n-p); both ascending.
double KthDistance(const std::vector<double>& w, size_t p, double m, size_t k) {
  const size_t na = p, nb = w.size() - p;
  auto A = [&](size_t i) { return m - w[p - 1 - i]; };
  auto B = [&](size_t j) { return w[p + j] - m; };
  // Choose i elements from A (and k + 1 - i from B) so that the (k+1) smallest are taken.
  size_t lo = k + 1 > nb ? k + 1 - nb : 0, hi = std::min(k + 1, na);
  while (lo < hi) {
    size_t i = (lo + hi) / 2;  // i from A, k+1-i from B
    size_t j = k + 1 - i;
    // If A(i) (the next A) is smaller than B(j-1) (the last taken B), take more from A.
    if (i < na && j > 0 && A(i) < B(j - 1)) {
      lo = i + 1;
    } else {
      hi = i;
    }
  }
  size_t i = lo, j = k + 1 - i;
  double a = i > 0 ? A(i - 1) : -1.0;
  double b = j > 0 ? B(j - 1) : -1.0;
  return std::max(a, b);
}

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

int64_t HampelFilter(std::vector<double>& x, double rate_hz, const HampelOptions& opt) {
  if (!opt.enabled) return 0;
  std::string error;
  if (!opt.IsValid(&error)) throw SpecError(error);
  const int64_t n = int64_t(x.size());
  // At least MATLAB's default half-window of 3 samples: a 1 s window on 1 Hz data (Stable32
  // series) would otherwise judge each sample by its two neighbours.
  // Capped at the series length: a wider window sees the same samples, and a declared rate of
  // 1e12 Hz must not size a buffer from the rate.
  const double wanted = std::min(opt.window_s * rate_hz, 1e15);
  const int64_t k = std::max<int64_t>(3, std::min<int64_t>(std::llround(wanted), n));
  std::vector<double> win;
  win.reserve(size_t(2 * k + 1));
  auto add = [&](double v) {
    if (std::isnan(v)) return;
    win.insert(std::upper_bound(win.begin(), win.end(), v), v);
  };
  auto remove = [&](double v) {
    if (std::isnan(v)) return;
    win.erase(std::lower_bound(win.begin(), win.end(), v));
  };
  // One shift instead of an erase and an insert: only the elements between the two positions
  // move (about w/3 for stationary data instead of w).
  auto replace = [&](double old_v, double new_v) {
    if (std::isnan(old_v) || std::isnan(new_v)) {
      remove(old_v);
      add(new_v);
      return;
    }
    size_t i = size_t(std::lower_bound(win.begin(), win.end(), old_v) - win.begin());
    size_t j = size_t(std::upper_bound(win.begin(), win.end(), new_v) - win.begin());
    if (j > i) {
      std::copy(win.begin() + i + 1, win.begin() + j, win.begin() + i);
      win[j - 1] = new_v;
    } else {
      std::copy_backward(win.begin() + j, win.begin() + i, win.begin() + i + 1);
      win[j] = new_v;
    }
  };
  // Windows read original values; x[i] is overwritten at step i, so the originals of the last
  // k + 1 positions (the ones still leaving the window) are kept in a ring instead of a copy
  // of the whole channel.
  std::vector<double> ring(static_cast<size_t>(k + 1));
  auto original = [&](int64_t i) { return ring[size_t(i % (k + 1))]; };
  for (int64_t i = 0; i <= std::min(k, n - 1); ++i) add(x[size_t(i)]);
  int64_t replaced = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (i > 0) {
      const bool enter = i + k < n, leave = i - k - 1 >= 0;
      if (enter && leave) {
        replace(original(i - k - 1), x[size_t(i + k)]);
      } else if (enter) {
        add(x[size_t(i + k)]);
      } else if (leave) {
        remove(original(i - k - 1));
      }
    }
    const double v = x[size_t(i)];
    ring[size_t(i % (k + 1))] = v;
    if (std::isnan(v) || win.size() < 3) continue;
    const size_t w = win.size();
    const double med = w % 2 ? win[w / 2] : 0.5 * (win[w / 2 - 1] + win[w / 2]);
    const double dev = std::abs(v - med);
    if (dev <= opt.nsigma * opt.sigma_floor) continue;  // within the floor: never an outlier
    const size_t p = size_t(std::lower_bound(win.begin(), win.end(), med) - win.begin());
    double mad =
        w % 2 ? KthDistance(win, p, med, w / 2)
              : 0.5 * (KthDistance(win, p, med, w / 2 - 1) + KthDistance(win, p, med, w / 2));
    const double sigma = std::max(kMadToSigma * mad, opt.sigma_floor);
    if (dev > opt.nsigma * sigma) {
      x[size_t(i)] = med;
      ++replaced;
    }
  }
  return replaced;
}

}  // namespace mocapnoise
