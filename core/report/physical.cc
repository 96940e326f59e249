#include "mocapnoise/report/physical.h"

#include <cmath>
#include <numbers>

namespace mocapnoise::report {

using nlohmann::json;

json PhysicalJson(const NoiseModel& m, double tau0_s) {
  json j;
  // White FM, one-sided S_y(f) = h0 up to the Nyquist frequency 1/(2 tau0): the variance of
  // one sample is the PSD integrated over the band, h0 / (2 tau0) (docs/method.md §9.1; it is
  // also the white AVAR h0 / (2 tau) at tau = tau0).
  j["white_rms_per_frame"] = std::sqrt(m.h_0 / (2 * tau0_s));
  // Random-walk FM, S_y = h_m2 f^-2, is a Wiener process whose change over T has variance
  // K^2 T with K^2 = 2 pi^2 h_m2 (AVAR K^2 tau / 3 = (2 pi^2 / 3) h_m2 tau; IEEE 952's rate
  // random walk K; §9.2).
  j["random_walk_k"] = std::numbers::pi * std::sqrt(2 * m.h_m2);
  // Flicker FM: a flat ADEV floor sqrt(2 ln 2 h_m1) (§1.1).
  j["flicker_floor"] = std::sqrt(2 * std::numbers::ln2 * m.h_m1);
  // Linear drift R in unit/s as the model holds it (AVAR R^2 tau^2 / 2).
  j["drift_rate"] = m.drift;
  json gm = json::array();
  for (const GaussMarkovTerm& g : m.gauss_markov) {
    // Ornstein-Uhlenbeck process with driving intensity q_c^2: stationary variance
    // sigma_GM^2 = q_c^2 T_c / 2 (§1.2, §9.3).
    gm.push_back({{"sigma", g.qc * std::sqrt(g.tc_s / 2)}, {"tc_s", g.tc_s}});
  }
  j["gauss_markov"] = gm;
  json sn = json::array();
  for (const SinusoidTerm& s : m.sinusoids) {
    // A sin(2 pi f0 t + phi): peak A, RMS A / sqrt 2 (§1.3).
    sn.push_back({{"amplitude", s.amplitude},
                  {"rms", s.amplitude / std::numbers::sqrt2},
                  {"f0_hz", s.f0_hz},
                  {"period_s", s.f0_hz > 0 ? 1 / s.f0_hz : 0.0}});
  }
  j["sinusoids"] = sn;
  return j;
}

}  // namespace mocapnoise::report
