// HampelFilter against a straightforward implementation of the same semantics (MATLAB
// `hampel` with a MAD floor, docs/method.md §6): for each sample, the original values of the
// window [i-k, i+k] clipped to the series, NaN skipped, at least 3 values; median m,
// MAD = median |w - m|, sigma = max(1.4826 MAD, floor); replaced by m when |x_i - m| > n sigma.
// Values must agree exactly (same doubles, same replacement count).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "mocapnoise/signal.h"

namespace mocapnoise {
namespace {

double SortedMedian(std::vector<double>& v) {
  std::sort(v.begin(), v.end());
  const size_t w = v.size();
  return w % 2 ? v[w / 2] : 0.5 * (v[w / 2 - 1] + v[w / 2]);
}

// `stable`: the window sorted stably (equal values, -0.0 and 0.0 among them, in time order, as
// the filter's sorted window holds them), so that a median of signed zeros has the same sign
// bit (MatchesTheStableReferenceBitForBit).
int64_t ReferenceHampel(std::vector<double>& x, double rate_hz, const HampelOptions& opt,
                        bool stable = false) {
  const int64_t n = int64_t(x.size());
  const int64_t k =
      std::max<int64_t>(3, std::min<int64_t>(std::llround(opt.window_s * rate_hz), n));
  const std::vector<double> original = x;
  int64_t replaced = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (std::isnan(original[size_t(i)])) continue;
    std::vector<double> w;
    for (int64_t j = std::max<int64_t>(0, i - k); j <= std::min(n - 1, i + k); ++j) {
      if (!std::isnan(original[size_t(j)])) w.push_back(original[size_t(j)]);
    }
    if (w.size() < 3) continue;
    if (stable) {
      std::stable_sort(w.begin(), w.end());
    } else {
      std::sort(w.begin(), w.end());
    }
    const size_t m = w.size();
    const double med = m % 2 ? w[m / 2] : 0.5 * (w[m / 2 - 1] + w[m / 2]);
    std::vector<double> d;
    for (double v : w) d.push_back(std::abs(v - med));
    const double mad = SortedMedian(d);
    const double sigma = std::max(1.482602218505602 * mad, opt.sigma_floor);
    if (std::abs(original[size_t(i)] - med) > opt.nsigma * sigma) {
      x[size_t(i)] = med;
      ++replaced;
    }
  }
  return replaced;
}

void ExpectSame(const std::vector<double>& input, double rate_hz, const HampelOptions& opt,
                const std::string& what) {
  std::vector<double> ours = input, ref = input;
  const int64_t n_ours = HampelFilter(ours, rate_hz, opt);
  const int64_t n_ref = ReferenceHampel(ref, rate_hz, opt);
  ASSERT_EQ(n_ours, n_ref) << what;
  for (size_t i = 0; i < input.size(); ++i) {
    if (std::isnan(ref[i])) {
      ASSERT_TRUE(std::isnan(ours[i])) << what << " i=" << i;
    } else {
      ASSERT_EQ(ours[i], ref[i]) << what << " i=" << i;
    }
  }
}

// Gaussian noise with spikes, optional quantisation (ties, MAD at the floor) and NaN gaps.
std::vector<double> Series(std::mt19937_64& rng, size_t n, double quantum, double gap_rate) {
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> v(n);
  double walk = 0;
  for (size_t i = 0; i < n; ++i) {
    walk += 0.05 * g(rng);
    double s = g(rng) + walk + (u(rng) < 0.02 ? 20 * g(rng) : 0);
    if (quantum > 0) s = std::round(s / quantum) * quantum;
    v[i] = s;
  }
  for (size_t i = 0; i < n; ++i) {
    if (u(rng) < gap_rate) {
      const size_t len = 1 + size_t(u(rng) * 40);
      for (size_t j = i; j < std::min(n, i + len); ++j) {
        v[j] = std::numeric_limits<double>::quiet_NaN();
      }
    }
  }
  return v;
}

TEST(HampelFilter, MatchesTheStraightforwardFilterOnRandomSeries) {
  int cases = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    std::mt19937_64 rng(seed);
    const size_t n = 1 + size_t(rng() % 3000);
    const double half_windows_s[] = {0.01, 0.05, 0.2, 1.0, 30.0};
    const double quanta[] = {0.0, 0.5, 2.0, 10.0};  // 10: nearly constant, MAD 0
    const double gap_rates[] = {0.0, 0.001, 0.05};
    const double window_s = half_windows_s[seed % 5];
    const double quantum = quanta[(seed / 5) % 4];
    const double gaps = gap_rates[(seed / 20) % 3];
    std::vector<double> v = Series(rng, n, quantum, gaps);
    HampelOptions opt;
    opt.window_s = window_s;
    opt.nsigma = seed % 2 ? 3.0 : 5.0;
    opt.sigma_floor = seed % 3 == 0 ? 0.0 : (seed % 3 == 1 ? 0.1 : 1.0);
    ExpectSame(v, 100.0, opt,
               "seed " + std::to_string(seed) + " n " + std::to_string(n) + " window_s " +
                   std::to_string(window_s) + " quantum " + std::to_string(quantum));
    ++cases;
  }
  EXPECT_EQ(cases, 60);
}

// The default window (241 samples at 120 Hz) on skewed and heavy-tailed noise, where the MAD's
// lower bound (two order statistics near the quartiles) is well below the MAD, so that many
// samples lie between the two thresholds and take the exact path; with gaps, quantised values
// (MAD 0 and ties at the floor) and floors on either side of the noise.
TEST(HampelFilter, MatchesTheStraightforwardFilterWithTheDefaultWindowOnSkewedNoise) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  int cases = 0;
  for (uint64_t seed = 100; seed < 140; ++seed) {
    std::mt19937_64 rng(seed);
    std::exponential_distribution<double> e(1.0);
    std::student_t_distribution<double> t(2.0);
    std::uniform_real_distribution<double> u(0, 1);
    const size_t n = 2000 + size_t(rng() % 4000);
    const double quantum = (seed % 4 == 0) ? 0.25 : 0.0;
    std::vector<double> v(n);
    for (size_t i = 0; i < n; ++i) {
      double s = seed % 2 ? e(rng) : t(rng);  // one-sided or heavy tails
      if (u(rng) < 0.3) s *= 0.1;             // a mixture: quartiles far from symmetric
      if (quantum > 0) s = std::round(s / quantum) * quantum;
      v[i] = (u(rng) < 0.01) ? nan : s + 1e-3 * double(i);
    }
    HampelOptions opt;  // window 1 s: k = 120
    opt.nsigma = (seed % 3 == 0) ? 2.0 : (seed % 3 == 1 ? 3.0 : 5.0);
    opt.sigma_floor = (seed % 5 == 0) ? 0.0 : (seed % 5 == 1 ? 0.05 : 0.3);
    ExpectSame(v, 120.0, opt, "seed " + std::to_string(seed) + " n " + std::to_string(n));
    ++cases;
  }
  EXPECT_EQ(cases, 40);
}

TEST(HampelFilter, MatchesTheStraightforwardFilterOnEdgeCases) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  HampelOptions opt;
  opt.window_s = 0.03;  // k = 3 at 100 Hz
  const std::vector<std::vector<double>> inputs = {
      {},
      {1.0},
      {1.0, 2.0},
      {1.0, 2.0, 100.0},
      {nan, nan, nan, nan},
      {1, nan, 1, nan, 50, nan, 1, nan, 1},
      {5, 5, 5, 5, 5, 5, 5, 6, 5, 5, 5, 5},        // MAD 0: the floor decides
      {0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 1, 1, 9, 9},  // ties, even windows
      {1e300, -1e300, 0, 1, 2, 3, 4, 5, 6},
      {-0.0, 0.0, -0.0, 0.0, 1e-9, 0.0, -0.0},
      {1, 2, inf, 3, 4, -inf, 5, 6, 7, inf, 8},  // infinite values (the medians stay finite)
  };
  for (double floor : {0.0, 0.0029, 10.0}) {
    opt.sigma_floor = floor;
    for (size_t c = 0; c < inputs.size(); ++c) {
      ExpectSame(inputs[c], 100.0, opt, "edge case " + std::to_string(c));
    }
  }
  // A window wider than the series, and the default window on a short series.
  std::mt19937_64 rng(7);
  ExpectSame(Series(rng, 50, 0.0, 0.0), 120.0, HampelOptions{}, "window > series");
  ExpectSame(Series(rng, 2000, 0.01, 0.01), 120.0, HampelOptions{}, "default window");
}

TEST(HampelFilter, MatchesTheStableReferenceBitForBit) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const int64_t half_windows[] = {3, 4, 7, 8, 15, 16, 17, 31, 32, 120, 255, 256, 300, 2000};
  int cases = 0;
  for (uint64_t seed = 1; seed <= 168; ++seed) {
    std::mt19937_64 rng(1000 + seed);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    const int64_t k = half_windows[seed % 14];
    const size_t n = size_t(k) / 2 + size_t(rng() % uint64_t(std::min<int64_t>(4 * k, 1200) + 600));
    const int kind = int(seed / 14) % 6;
    std::vector<double> v(n);
    double walk = 0;
    for (size_t i = 0; i < n; ++i) {
      walk += 0.05 * g(rng);
      double s = g(rng) + walk + (u(rng) < 0.02 ? 20 * g(rng) : 0);
      if (kind == 1) s = std::round(s);                // ties
      if (kind == 2) s = (i / 97) % 3 == 0 ? 2.5 : s;  // constant runs
      if (kind == 3) s = u(rng) < 0.7 ? (u(rng) < 0.5 ? -0.0 : 0.0) : std::round(s);
      if (kind == 4 && u(rng) < 0.01) s = u(rng) < 0.5 ? inf : -inf;  // medians stay finite
      if (kind == 5) s = std::round(s / 3);  // few values: the entering equals the leaving
      v[i] = s;
    }
    if (seed % 2 == 0) {  // NaN gaps: windows of every size near the edges of a gap
      for (size_t i = 0; i < n; ++i) {
        if (u(rng) < 0.004) {
          const size_t len = 1 + size_t(u(rng) * double(2 * k));
          for (size_t j = i; j < std::min(n, i + len); ++j) v[j] = nan;
        }
      }
    }
    HampelOptions opt;
    opt.window_s = double(k) / 100.0;
    opt.nsigma = kind == 5 ? 1.0 : (seed % 3 == 0 ? 2.0 : 3.0);
    opt.sigma_floor = kind == 3 ? 0.0 : (seed % 5 == 0 ? 0.0 : 0.2);
    std::vector<double> ours = v, ref = v;
    const std::string what = "seed " + std::to_string(seed) + " k " + std::to_string(k) + " n " +
                             std::to_string(n) + " kind " + std::to_string(kind);
    ASSERT_EQ(HampelFilter(ours, 100.0, opt), ReferenceHampel(ref, 100.0, opt, /*stable=*/true))
        << what;
    ASSERT_EQ(std::memcmp(ours.data(), ref.data(), n * sizeof(double)), 0) << what;
    ++cases;
  }
  EXPECT_EQ(cases, 168);
}

}  // namespace
}  // namespace mocapnoise
