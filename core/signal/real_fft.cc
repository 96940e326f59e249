#include "signal/real_fft.h"

#include <fftw3.h>

#include <mutex>
#include <new>
#include <stdexcept>
#include <string>

namespace mocapnoise::signal_internal {

namespace {
// FFTW's planner and plan destruction are not thread-safe (FFTW manual §5.4); execution is.
std::mutex& PlannerMutex() {
  static std::mutex m;
  return m;
}
}  // namespace

RealFft::RealFft(int64_t n) : n_(n) {
  if (n < 2) throw std::invalid_argument("RealFft: length " + std::to_string(n) + " < 2");
  in_ = fftw_alloc_real(size_t(n));
  // fftw_complex is double[2], layout-compatible with std::complex<double> (FFTW manual §4.1.1).
  out_ = reinterpret_cast<std::complex<double>*>(fftw_alloc_complex(size_t(n / 2 + 1)));
  if (in_ == nullptr || out_ == nullptr) {
    fftw_free(in_);
    fftw_free(out_);
    throw std::bad_alloc();
  }
  std::lock_guard<std::mutex> lock(PlannerMutex());
  // FFTW_ESTIMATE does not touch the arrays while planning; out-of-place r2c keeps its input.
  plan_ = fftw_plan_dft_r2c_1d(int(n), in_, reinterpret_cast<fftw_complex*>(out_),
                               FFTW_ESTIMATE | FFTW_PRESERVE_INPUT);
  if (plan_ == nullptr) {
    fftw_free(in_);
    fftw_free(out_);
    throw std::runtime_error("RealFft: FFTW could not plan length " + std::to_string(n));
  }
}

RealFft::~RealFft() {
  {
    std::lock_guard<std::mutex> lock(PlannerMutex());
    fftw_destroy_plan(plan_);
  }
  fftw_free(in_);
  fftw_free(out_);
}

std::span<const std::complex<double>> RealFft::Forward() {
  fftw_execute(plan_);
  return {out_, size_t(n_ / 2 + 1)};
}

}  // namespace mocapnoise::signal_internal
