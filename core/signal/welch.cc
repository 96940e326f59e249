// Welch PSD and line detection (METHOD.md §7, with a narrower floor window): Hann window, 50 %
// overlap, one-sided density in unit^2/Hz (its floor equals h0 for white noise); peaks are bins
// over a running-median floor beyond the chi-square threshold with a Bonferroni correction, refined
// by parabolic interpolation on ln P, amplitude from the integrated excess power A = sqrt(2 sum
// (P-floor) df).

#include <algorithm>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/FFT>

#include "mocapnoise/signal.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {

std::optional<PsdResult> WelchPsd(std::span<const double> x, double rate_hz,
                                  const WelchOptions& options) {
  const int64_t n = int64_t(x.size());
  int64_t nper = options.nperseg;
  while (nper > 16 && nper * 4 > n) nper /= 2;
  if (nper < 16 || n < nper) return std::nullopt;
  // Gaps (occlusions) split the record: shorten segments until at least 8 fit between them.
  std::vector<int64_t> gaps_before(size_t(n) + 1, 0);
  for (int64_t i = 0; i < n; ++i)
    gaps_before[size_t(i + 1)] = gaps_before[size_t(i)] + std::isnan(x[size_t(i)]);
  auto usable = [&](int64_t len) {
    int64_t count = 0;
    for (int64_t s = 0; s + len <= n; s += len / 2)
      count += gaps_before[size_t(s + len)] == gaps_before[size_t(s)];
    return count;
  };
  while (nper > 256 && usable(nper) < 8) nper /= 2;
  const int64_t step = nper / 2;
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
  Eigen::FFT<double> fft;
  std::vector<double> seg(static_cast<size_t>(nper));
  std::vector<std::complex<double>> spec;
  for (int64_t start = 0; start + nper <= n; start += step) {
    bool gap = false;
    long double mean = 0;
    for (int64_t i = 0; i < nper; ++i) {
      double v = x[size_t(start + i)];
      if (std::isnan(v)) {
        gap = true;
        break;
      }
      mean += v;
    }
    if (gap) continue;
    mean /= nper;
    for (int64_t i = 0; i < nper; ++i) {
      seg[size_t(i)] = (x[size_t(start + i)] - double(mean)) * window[size_t(i)];
    }
    fft.fwd(spec, seg);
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

  // Running-median floor over +-24 bins, leaving out the +-2-bin Hann main lobe so a line
  // does not raise its own floor and a steep red continuum is not mistaken for one.
  const int64_t half = 24;
  std::vector<double> floor(static_cast<size_t>(bins));
  std::vector<double> buf;
  for (int64_t b = 0; b < bins; ++b) {
    int64_t lo = std::max<int64_t>(1, b - half), hi = std::min(bins - 1, b + half);
    buf.clear();
    for (int64_t j = lo; j <= hi; ++j) {
      if (std::abs(j - b) > 2) buf.push_back(out.density[size_t(j)]);
    }
    if (buf.empty()) buf.push_back(out.density[size_t(b)]);
    std::nth_element(buf.begin(), buf.begin() + buf.size() / 2, buf.end());
    floor[size_t(b)] = buf[buf.size() / 2];
  }
  // Hann with 50 % overlap: nu ~ 2K * 0.94 (Welch 1967); the median floor sits at
  // chi2 median/nu of the mean, corrected below.
  const double nu = std::max(2.0, 2.0 * out.segments * 0.94);
  const double median_ratio = ChiSquareQuantile(0.5, nu) / nu;
  const double threshold =
      ChiSquareQuantile(1 - options.false_alarm / double(bins), nu) / nu / median_ratio;
  std::vector<SpectralPeak> peaks;
  for (int64_t b = 3; b < bins - 1; ++b) {
    const double p = out.density[size_t(b)];
    if (!(p > threshold * floor[size_t(b)])) continue;
    if (!(p >= out.density[size_t(b - 1)] && p > out.density[size_t(b + 1)])) continue;
    double l = std::log(out.density[size_t(b - 1)]), c = std::log(p),
           r = std::log(out.density[size_t(b + 1)]);
    double denom = l - 2 * c + r;
    double delta = denom != 0 ? 0.5 * (l - r) / denom : 0.0;
    double excess = 0;
    for (int64_t j = std::max<int64_t>(1, b - 3); j <= std::min(bins - 1, b + 3); ++j) {
      excess += std::max(0.0, out.density[size_t(j)] - floor[size_t(j)] / median_ratio);
    }
    SpectralPeak pk;
    pk.f_hz = (double(b) + std::clamp(delta, -0.5, 0.5)) * out.df_hz;
    pk.amplitude = std::sqrt(2 * excess * out.df_hz);
    pk.significance = p / (floor[size_t(b)] / median_ratio);
    peaks.push_back(pk);
  }
  std::sort(peaks.begin(), peaks.end(), [](const SpectralPeak& a, const SpectralPeak& b) {
    return a.significance > b.significance;
  });
  if (int(peaks.size()) > options.max_peaks) peaks.resize(size_t(options.max_peaks));
  out.peaks = std::move(peaks);
  return out;
}

}  // namespace mocapnoise
