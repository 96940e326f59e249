// WelchPsd against the definition (docs/method.md §7): a direct O(n * nperseg) DFT in long
// double of each gap-free, mean-removed, Hann-windowed half-overlapping segment, one-sided
// density 2 |X_k|^2 / (fs * sum w^2 * K) (not doubled at DC and Nyquist). It checks the FFT and
// the block sums that find each segment's mean and gaps, over seeds, lengths, offsets and gaps.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "mocapnoise/signal.h"

namespace mocapnoise {
namespace {

struct Reference {
  std::vector<double> density;
  int segments = 0;
};

Reference DirectWelch(const std::vector<double>& x, int64_t nper, double rate_hz) {
  const int64_t bins = nper / 2 + 1;
  Reference ref;
  ref.density.assign(size_t(bins), 0.0);
  std::vector<long double> w(static_cast<size_t>(nper));
  long double wss = 0;
  for (int64_t i = 0; i < nper; ++i) {
    w[size_t(i)] = 0.5L - 0.5L * std::cos(2 * M_PIl * i / nper);  // periodic Hann
    wss += w[size_t(i)] * w[size_t(i)];
  }
  std::vector<long double> cos_table(static_cast<size_t>(nper)), sin_table(cos_table.size());
  for (int64_t m = 0; m < nper; ++m) {
    cos_table[size_t(m)] = std::cos(2 * M_PIl * m / nper);
    sin_table[size_t(m)] = -std::sin(2 * M_PIl * m / nper);
  }
  for (int64_t start = 0; start + nper <= int64_t(x.size()); start += nper / 2) {
    long double mean = 0;
    bool gap = false;
    for (int64_t i = 0; i < nper; ++i) {
      gap |= std::isnan(x[size_t(start + i)]);
      mean += x[size_t(start + i)];
    }
    if (gap) continue;
    mean /= nper;
    for (int64_t k = 0; k < bins; ++k) {
      long double re = 0, im = 0;
      for (int64_t j = 0; j < nper; ++j) {
        const long double v = (x[size_t(start + j)] - mean) * w[size_t(j)];
        re += v * cos_table[size_t((k * j) % nper)];
        im += v * sin_table[size_t((k * j) % nper)];
      }
      ref.density[size_t(k)] += double(re * re + im * im);
    }
    ++ref.segments;
  }
  for (int64_t k = 0; k < bins; ++k) {
    const double scale = (k == 0 || k == bins - 1) ? 1.0 : 2.0;
    ref.density[size_t(k)] *= scale / (rate_hz * double(wss) * ref.segments);
  }
  return ref;
}

TEST(WelchReference, EqualsTheDirectDftOverSeedsLengthsOffsetsAndGaps) {
  constexpr int64_t kNper = 256;  // the shortest segment WelchPsd keeps when gaps split a record
  constexpr double kRateHz = 120;
  int checked = 0;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal;
    const int64_t n = kNper * (14 + int64_t(seed)) + int64_t(seed * 37 % kNper);
    // A marker coordinate: a large offset (mm), white noise, a slow walk and a line.
    const double offset_mm = seed % 2 ? 1834.25 : -12.5;
    std::vector<double> x(static_cast<size_t>(n));
    double walk = 0;
    for (int64_t i = 0; i < n; ++i) {
      walk += 2e-4 * normal(rng);
      x[size_t(i)] = offset_mm + 0.02 * normal(rng) + walk +
                     3e-3 * std::sin(2 * M_PI * 7.3 * double(i) / kRateHz);
    }
    // Gaps (occlusions) in seeds 3..8: single samples and a run, anywhere in a block.
    if (seed >= 3) {
      std::uniform_int_distribution<int64_t> at(0, n - 1);
      for (unsigned g = 0; g < seed - 2; ++g) x[size_t(at(rng))] = NAN;
      const int64_t run = at(rng);
      for (int64_t i = run; i < std::min(n, run + 40); ++i) x[size_t(i)] = NAN;
    }
    WelchOptions options;
    options.nperseg = kNper;
    const auto psd = WelchPsd(x, kRateHz, options);
    const Reference ref = DirectWelch(x, kNper, kRateHz);
    if (ref.segments < 8) continue;  // WelchPsd shortens segments below 8 gap-free ones
    ASSERT_TRUE(psd.has_value()) << "seed " << seed;
    ASSERT_EQ(psd->density.size(), ref.density.size()) << "seed " << seed;
    EXPECT_EQ(psd->segments, ref.segments) << "seed " << seed;
    EXPECT_DOUBLE_EQ(psd->df_hz, kRateHz / kNper);
    double peak = 0;
    for (double d : ref.density) peak = std::max(peak, d);
    for (size_t k = 0; k < ref.density.size(); ++k) {
      // Relative to the bin, with an absolute floor far below the white level (the DC bin is
      // the difference of large sums, whose round-off scales with the offset).
      EXPECT_NEAR(psd->density[k], ref.density[k], 1e-9 * ref.density[k] + 1e-12 * peak)
          << "seed " << seed << " bin " << k;
    }
    ++checked;
  }
  EXPECT_GE(checked, 6) << "too few seeds left 8 gap-free segments";
}

TEST(WelchReference, ASegmentLengthThatIsNotAPowerOfTwoIsRefused) {
  std::vector<double> x(4096, 1.0);
  for (int64_t bad : {0, 8, 300, 1000}) {
    WelchOptions options;
    options.nperseg = bad;
    EXPECT_THROW(WelchPsd(x, 120, options), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace mocapnoise
