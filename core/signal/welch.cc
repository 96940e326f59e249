// Welch PSD and line detection (docs/method.md §7, with a narrower floor window): Hann window, 50 %
// overlap, one-sided density in unit^2/Hz (its floor equals h0 for white noise); peaks are bins
// over a running-median floor beyond the chi-square threshold with a Bonferroni correction, refined
// by parabolic interpolation on ln P, amplitude from the integrated excess power A = sqrt(2 sum
// (P-floor) df).

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

#include "mocapnoise/signal.h"
#include "mocapnoise/stability.h"
#include "signal/real_fft.h"

namespace mocapnoise {

namespace {

// Sums of the record's consecutive blocks of `length` samples (NaN where a block holds a gap),
// in long double as the segment means were: every segment of every periodogram below is a run of
// whole blocks, so the record is summed once, not twice per segment length.
struct BlockSums {
  int64_t length = 0;
  std::vector<long double> sums;
};

BlockSums SumBlocks(std::span<const double> x, int64_t length) {
  BlockSums blocks;
  blocks.length = length;
  blocks.sums.resize(x.size() / size_t(length));
  for (size_t j = 0; j < blocks.sums.size(); ++j) {
    long double sum = 0;
    for (const double v : x.subspan(j * size_t(length), size_t(length))) sum += v;
    blocks.sums[j] = sum;
  }
  return blocks;
}

// Averaged Hann periodogram with segments of `nper` samples (a multiple of 2 * blocks.length);
// segments touching a gap skipped.
std::optional<PsdResult> Periodogram(std::span<const double> x, int64_t nper, double rate_hz,
                                     const BlockSums& blocks) {
  const int64_t n = int64_t(x.size());
  const int64_t step = nper / 2;
  const int64_t blocks_per_segment = nper / blocks.length;
  std::vector<double> window(static_cast<size_t>(nper));
  double wss = 0;
  for (int64_t i = 0; i < nper; ++i) {
    window[size_t(i)] = 0.5 - 0.5 * std::cos(2 * M_PI * double(i) / double(nper));  // periodic Hann
    wss += window[size_t(i)] * window[size_t(i)];
  }
  const int64_t bins = nper / 2 + 1;
  PsdResult out;
  out.df_hz = rate_hz / double(nper);
  out.density.assign(size_t(bins), 0.0);
  signal_internal::RealFft fft(nper);
  const std::span<double> seg = fft.input();
  for (int64_t start = 0; start + nper <= n; start += step) {
    long double mean = 0;
    for (int64_t j = start / blocks.length, end = j + blocks_per_segment; j < end; ++j) {
      mean += blocks.sums[size_t(j)];
    }
    if (std::isnan(mean)) continue;  // a gap
    mean /= nper;
    for (int64_t i = 0; i < nper; ++i) {
      seg[size_t(i)] = (x[size_t(start + i)] - double(mean)) * window[size_t(i)];
    }
    const std::span<const std::complex<double>> spec = fft.Forward();
    for (int64_t b = 0; b < bins; ++b) out.density[size_t(b)] += std::norm(spec[size_t(b)]);
    ++out.segments;
  }
  if (out.segments == 0) return std::nullopt;
  // One-sided density: 2 |X|^2 / (fs sum w^2), not doubled at DC and Nyquist.
  const double norm = 1.0 / (rate_hz * wss * out.segments);
  for (int64_t b = 0; b < bins; ++b) {
    double scale = (b == 0 || b == bins - 1) ? 1.0 : 2.0;
    out.density[size_t(b)] *= scale * norm;
  }
  return out;
}

// Lines of `psd` at frequencies below `f_max_hz`: bins over a running-median floor (+-24 bins,
// symmetric, narrowed near the ends, leaving out the +-2-bin Hann main lobe) beyond the
// chi-square threshold with a Bonferroni correction over the bins tested.
void DetectLines(const PsdResult& psd, const WelchOptions& options, double f_max_hz,
                 std::vector<SpectralPeak>& peaks) {
  const int64_t bins = int64_t(psd.density.size());
  const int64_t half = 24;
  const int64_t last = std::min<int64_t>(bins - 2, int64_t(f_max_hz / psd.df_hz));
  std::vector<double> floor(static_cast<size_t>(bins), 0.0);
  std::vector<double> buf;
  int64_t tested = 0;
  for (int64_t b = 5; b <= last; ++b) {
    const int64_t hw = std::min({half, b - 1, bins - 1 - b});
    if (hw < 4) continue;
    buf.clear();
    for (int64_t j = b - hw; j <= b + hw; ++j) {
      if (std::abs(j - b) > 2) buf.push_back(psd.density[size_t(j)]);
    }
    std::nth_element(buf.begin(), buf.begin() + buf.size() / 2, buf.end());
    floor[size_t(b)] = buf[buf.size() / 2];
    ++tested;
  }
  if (tested == 0) return;
  // Hann with 50 % overlap: nu ~ 2K * 0.94 (Welch 1967); the median floor sits at the chi2
  // median over nu of the mean density.
  const double nu = std::max(2.0, 2.0 * psd.segments * 0.94);
  const double median_ratio = ChiSquareQuantile(0.5, nu) / nu;
  const double threshold =
      ChiSquareQuantile(1 - options.false_alarm / double(tested), nu) / nu / median_ratio;
  for (int64_t b = 5; b <= last; ++b) {
    if (!(floor[size_t(b)] > 0)) continue;
    const double p = psd.density[size_t(b)];
    if (!(p > threshold * floor[size_t(b)])) continue;
    if (!(p >= psd.density[size_t(b - 1)] && p > psd.density[size_t(b + 1)])) continue;
    double l = std::log(psd.density[size_t(b - 1)]), c = std::log(p),
           r = std::log(psd.density[size_t(b + 1)]);
    double denom = l - 2 * c + r;
    double delta = denom != 0 ? 0.5 * (l - r) / denom : 0.0;
    double excess = 0;
    for (int64_t j = std::max<int64_t>(1, b - 3); j <= std::min(bins - 1, b + 3); ++j) {
      const double fl = floor[size_t(j)] > 0 ? floor[size_t(j)] : floor[size_t(b)];
      excess += std::max(0.0, psd.density[size_t(j)] - fl / median_ratio);
    }
    SpectralPeak pk;
    pk.f_hz = (double(b) + std::clamp(delta, -0.5, 0.5)) * psd.df_hz;
    pk.amplitude = std::sqrt(2 * excess * psd.df_hz);
    pk.significance = p / (floor[size_t(b)] / median_ratio);
    peaks.push_back(pk);
  }
}

}  // namespace

std::optional<PsdResult> WelchPsd(std::span<const double> x, double rate_hz,
                                  const WelchOptions& options) {
  const int64_t n = int64_t(x.size());
  int64_t nper = options.nperseg;
  if (nper < 16 || (nper & (nper - 1)) != 0) {
    throw std::invalid_argument("WelchPsd: nperseg " + std::to_string(nper) +
                                " is not a power of two >= 16");
  }
  while (nper > 16 && nper * 4 > n) nper /= 2;
  if (nper < 16 || n < nper) return std::nullopt;
  // Gaps (occlusions) split the record: shorten segments until at least 8 fit between them.
  // The gaps' positions, not a prefix count per sample (a zero-filled array as long as the
  // channel).
  std::vector<int64_t> gaps;
  for (int64_t i = 0; i < n; ++i) {
    if (std::isnan(x[size_t(i)])) gaps.push_back(i);
  }
  auto usable = [&](int64_t len) {
    int64_t count = 0;
    size_t g = 0;  // the first gap at or after the segment's start
    for (int64_t s = 0; s + len <= n; s += len / 2) {
      while (g < gaps.size() && gaps[g] < s) ++g;
      count += g == gaps.size() || gaps[g] >= s + len;
    }
    return count;
  };
  while (nper > kWelchMinGapFreeSegment && usable(nper) < 8) nper /= 2;
  const BlockSums blocks = SumBlocks(x, nper / 2);  // the longer segments are multiples of nper
  std::optional<PsdResult> out = Periodogram(x, nper, rate_hz, blocks);
  if (!out) return out;
  std::vector<SpectralPeak> peaks;
  DetectLines(*out, options, rate_hz, peaks);
  // Near DC the floor window is too narrow to trust: look there again with segments 4x longer
  // (finer bins) while at least 8 of them fit, so slow lines (the paper's 0.05 Hz) are found.
  double below = 28 * out->df_hz;
  for (int64_t longer = nper * 4; longer * 4 <= n && usable(longer) >= 8; longer *= 4) {
    auto fine = Periodogram(x, longer, rate_hz, blocks);
    if (!fine) break;
    std::vector<SpectralPeak> slow;
    DetectLines(*fine, options, below, slow);
    for (const SpectralPeak& p : slow) {
      bool duplicate = false;
      for (const SpectralPeak& q : peaks) duplicate |= std::abs(p.f_hz - q.f_hz) < 2 * out->df_hz;
      if (!duplicate) peaks.push_back(p);
    }
    below = 28 * fine->df_hz;
  }
  std::sort(peaks.begin(), peaks.end(), [](const SpectralPeak& a, const SpectralPeak& b) {
    return a.significance > b.significance;
  });
  if (int(peaks.size()) > options.max_peaks) peaks.resize(size_t(options.max_peaks));
  out->peaks = std::move(peaks);
  return out;
}

}  // namespace mocapnoise
