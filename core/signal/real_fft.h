#pragma once
// A forward real-to-complex FFT of one fixed length (FFTW, about 4x Eigen's kissfft at the
// Welch segment lengths). Internal to mocapnoise_core.

#include <complex>
#include <cstdint>
#include <span>

struct fftw_plan_s;  // FFTW's plan, kept out of this header

namespace mocapnoise::signal_internal {

// Invariants: input() holds n doubles, Forward() returns the n/2 + 1 non-negative-frequency
// bins of the unnormalised DFT sum_j x_j exp(-2 pi i k j / n). Planned with FFTW_ESTIMATE, so
// one machine gives the same bits on every run (FFTW_MEASURE may pick another algorithm per run).
// Objects may live on any threads: planning, the only step FFTW does not allow concurrently,
// is serialised inside.
class RealFft {
 public:
  explicit RealFft(int64_t n);
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  std::span<double> input() { return {in_, size_t(n_)}; }
  // Transforms input() (left unchanged) and returns the spectrum, valid until the next call.
  std::span<const std::complex<double>> Forward();

 private:
  int64_t n_;
  double* in_ = nullptr;
  std::complex<double>* out_ = nullptr;
  fftw_plan_s* plan_ = nullptr;
};

}  // namespace mocapnoise::signal_internal
