#pragma once
// A sinusoid component drawn as the envelope of its AVAR instead of its lobes, which fall to
// zero at every τ = n/f₀ and read as noise on a log-log plot.

#include <vector>

namespace mocapnoise::cli::plot {

// ADEV envelope at each tau (seconds) of a sinusoid of peak `amplitude` and frequency f0_hz,
// sampled every tau0_s (tau = m tau0).
std::vector<double> SinusoidEnvelope(double amplitude, double f0_hz, double tau0_s,
                                     const std::vector<double>& tau_s);

}  // namespace mocapnoise::cli::plot
