#pragma once
// Cleaning and spectral tools: the Hampel filter (docs/method.md §6), Welch PSD with line
// detection (§7) and the paper's Table 1 statistics for a marker pair (§1.5 items 3, 4).

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mocapnoise/recording.h"

namespace mocapnoise {

// Hampel outlier filter with MATLAB's semantics: window x(i-k .. i+k) truncated at the edges,
// median m_i, sigma_i = 1.4826 * MAD (floored), x_i replaced by m_i when |x_i - m_i| >
// nsigma * sigma_i (strict). All windows see the original data; NaN gaps are left out of the
// window statistics and stay gaps.
struct HampelOptions {
  bool enabled = true;
  // Half-window in seconds (k = max(3, round(window_s * rate)) samples each side). The paper: 1 s.
  double window_s = 1.0;
  // Threshold in robust sigmas. The paper used 3, which replaces 0.34 % of Gaussian samples
  // and biases white-noise AVAR by -3.4 % (docs/method.md §6). The default 5 catches gross events
  // (the paper's "crump") and leaves the white level unbiased (< 0.5 %, tested).
  double nsigma = 5.0;
  // Floor on sigma_i in the data unit: quantised data (Vicon's 0.01 mm) can have MAD 0,
  // which would flag every non-median sample; the floor is the quantisation SD q/sqrt(12).
  double sigma_floor = 0.01 / 3.4641016151377544;
  // Analyze sets sigma_floor per channel from the data's own resolution q (the file's scale
  // factor where it states one, else the smallest non-zero step between samples,
  // SmallestStep); false keeps sigma_floor as given.
  bool floor_from_data = true;

  bool IsValid(std::string* error) const;
};

// The smallest difference between consecutive non-NaN values that is more than rounding
// (1e-6 of the values): the resolution of quantised data; 0 when all values are equal or
// there are fewer than two.
double SmallestStep(std::span<const double> values);

// The smallest SmallestStep of any coordinate (x, y, z) of `markers`, 0 when none has one:
// a text recording's resolution (Recording::resolution), taken before resampling.
double MarkersSmallestStep(const std::vector<MarkerTrack>& markers);

// Filters `values` in place; returns how many samples were replaced. `replaced_at` (optional)
// receives their indices in increasing order.
int64_t HampelFilter(std::vector<double>& values, double rate_hz, const HampelOptions& options,
                     std::vector<int64_t>* replaced_at = nullptr);
// The half-window k in samples that HampelFilter uses on `samples` values at rate_hz.
int64_t HampelHalfWindow(double rate_hz, int64_t samples, const HampelOptions& options);

struct SpectralPeak {
  double f_hz = 0;
  double amplitude = 0;     // peak amplitude of the sinusoid, in the data unit
  double significance = 0;  // peak density over the running-median floor
};

struct PsdResult {
  double df_hz = 0;
  int segments = 0;
  std::vector<double> density;  // one-sided, unit^2/Hz, bins 0 .. nperseg/2
  std::vector<SpectralPeak> peaks;
};

struct WelchOptions {
  // Segment length, a power of two >= 16 (else WelchPsd throws std::invalid_argument); 2^14
  // gives 7.3 mHz bins at 120 Hz. Shorter records use the largest power of two <= N/4.
  int64_t nperseg = 1 << 14;
  // Family-wise false-alarm rate of the line detector (Bonferroni over bins).
  double false_alarm = 1e-3;
  int max_peaks = 10;
};

// The shortest segment WelchPsd falls back to when gaps split the record (shorter records
// start below it, at N/4).
inline constexpr int64_t kWelchMinGapFreeSegment = 256;

// Welch PSD (Hann, 50 % overlap, per-segment mean removal); segments touching a gap are
// skipped. nullopt when no whole segment is available.
std::optional<PsdResult> WelchPsd(std::span<const double> values, double rate_hz,
                                  const WelchOptions& options = {});

// The paper's Table 1 for two markers along one axis, with Eq. 12 and sigma_B corrected.
struct PairStats {
  std::string marker_a, marker_b;
  char axis = 'x';      // axis of largest mean separation
  int64_t samples = 0;  // frames where both markers are valid
  double mu1 = 0, sigma1 = 0, mu2 = 0, sigma2 = 0, cov12 = 0, rho12 = 0;
  double mu_L = 0, sigma_L = 0;  // Euclidean distance |A - B|
  double mu_e = 0;               // |mu1 - mu2|
  double sigma_A1 = 0, sigma_A2 = 0, sigma_B = 0, sigma_C = 0;
};

// Table 1 over the frames where both markers are valid (samples < 2: only names and count).
PairStats ComputePairStats(const MarkerTrack& a, const MarkerTrack& b);
// The same for markers a and b of a recording, read through Recording::deferred when it has
// one (the same bits as from stored tracks).
PairStats ComputePairStats(const Recording& rec, size_t a, size_t b);

}  // namespace mocapnoise
