#include "plot/plot_sinusoid.h"

#include <cmath>

namespace mocapnoise::cli::plot {

// The AVAR of m-sample averages of A sin(2π f₀ k τ0 + φ) (docs/method.md §1.3 and §1.4):
//
//   σ²(m τ0) = A² sin⁴(π f₀ m τ0) / (m² sin²(π f₀ τ0)),
//
// which tends to A² sin⁴(x)/x² with x = π f₀ τ for τ0 -> 0. The numerator's sin⁴ is the only
// oscillating factor, and it reaches its bound 1 first at x = π/2 (f₀τ = ½), where the curve
// and A²/(m sin(π f₀ τ0))² touch with the same slope. For x <= π/2 the curve itself is
// drawn (its single rising bump, maximum at f₀τ = 0.371); beyond, sin⁴ is replaced by 1:
//
//   envelope(τ) = A / (m sin(π f₀ τ0)),  ≈ A / (π f₀ τ)  (ADEV slope −1),
//
// which touches every later lobe at its maximum (x = π/2 + nπ) and never lies under it.
std::vector<double> SinusoidEnvelope(double amplitude, double f0_hz, double tau0_s,
                                     const std::vector<double>& tau_s) {
  std::vector<double> out;
  out.reserve(tau_s.size());
  const double s1 = std::sin(M_PI * f0_hz * tau0_s);
  for (double tau : tau_s) {
    const double m = tau / tau0_s;
    const double x = M_PI * f0_hz * tau;
    const double rise = x < M_PI / 2 ? std::sin(x) * std::sin(x) : 1.0;
    const double denominator = s1 != 0 ? m * std::abs(s1) : x;
    out.push_back(denominator > 0 ? amplitude * rise / denominator : 0.0);
  }
  return out;
}

}  // namespace mocapnoise::cli::plot
