#pragma once
// The paper's noise model as Allan variance versus tau (docs/method.md §1, with its corrections):
// five power-law terms, Gauss-Markov (exponentially correlated) terms, sinusoids and an
// optional linear drift. Frequency-type convention: the marker position is the averaged
// quantity, AVAR in mm^2.
//
// Invariant: every term's AVAR is >= 0 and linear in its amplitude parameter (h, q_c^2, A^2,
// R^2), which is what the variable-projection fit relies on (docs/method.md §4.1).

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace mocapnoise {

struct GaussMarkovTerm {
  double qc = 0;    // q_c in mm s^-1/2; stationary variance sigma^2 = q_c^2 T_c / 2 (mm^2)
  double tc_s = 0;  // correlation time T_c in s
};

struct SinusoidTerm {
  double amplitude = 0;  // peak amplitude A_s of the sinusoid in position, mm
  double f0_hz = 0;      // frequency, Hz
};

// S_y(f) = sum h_alpha f^alpha (one-sided, mm^2/Hz), plus the other terms.
struct NoiseModel {
  double h_m2 = 0;   // random walk h_-2, mm^2 s^-1
  double h_m1 = 0;   // flicker h_-1, mm^2
  double h_0 = 0;    // white h_0, mm^2 s
  double h_1 = 0;    // blue (flicker PM) h_1, mm^2 s^2
  double h_2 = 0;    // violet (white PM) h_2, mm^2 s^3
  double drift = 0;  // linear drift R, mm/s (AVAR R^2 tau^2 / 2)
  std::vector<GaussMarkovTerm> gauss_markov;
  std::vector<SinusoidTerm> sinusoids;

  // Every parameter finite and >= 0, T_c and f0 > 0.
  bool IsValid(std::string* error) const;
};

// Which formulas: the continuous-averaging forms (docs/method.md §8 "F1") or the exact AVAR of the
// sampled processes at tau = m tau0 (§1.4, "F3"), which the fitter uses by default because the
// continuous forms are biased at short tau (1.5x for RW at m = 1, 1.53x for a 0.1 s GM term,
// +5.3 % for a 15 Hz line). Sampled forms need tau to be a multiple of tau0.
enum class TermForm { kContinuous, kSampled };

struct ModelGrid {
  double tau0_s = 1.0 / 120;
  // Cut-off of the blue and violet terms; docs/method.md §1.1 fixes f_h = 1 / (2 tau0) (60 Hz at
  // 120 Hz).
  std::optional<double> f_h_hz;
  TermForm form = TermForm::kSampled;

  double fh() const { return f_h_hz ? *f_h_hz : 0.5 / tau0_s; }
};

// Names used for components: "random_walk", "flicker", "white", "blue", "violet", "drift",
// "gauss_markov_1"..., "sinusoid_1"...
struct ComponentCurve {
  std::string name;
  std::vector<double> avar;  // mm^2, one per tau
};

// AVAR of each nonzero-parameter term at each tau (seconds). Throws SpecError
// for an invalid model or non-positive tau.
std::vector<ComponentCurve> ComponentAvar(const NoiseModel& model, std::span<const double> tau_s,
                                          const ModelGrid& grid);

// Sum of the components.
std::vector<double> TotalAvar(const NoiseModel& model, std::span<const double> tau_s,
                              const ModelGrid& grid);

// Single-term "basis columns" with unit amplitude, for the linear part of the fit: h = 1,
// q_c = 1 (so the column multiplies q_c^2), A = 1 (multiplies A^2), R = 1 (multiplies R^2).
double RandomWalkAvar(double tau_s, const ModelGrid& grid);                // per unit h_-2
double FlickerAvar(double tau_s, const ModelGrid& grid);                   // per unit h_-1
double WhiteAvar(double tau_s, const ModelGrid& grid);                     // per unit h_0
double BlueAvar(double tau_s, const ModelGrid& grid);                      // per unit h_1
double VioletAvar(double tau_s, const ModelGrid& grid);                    // per unit h_2
double DriftAvar(double tau_s, const ModelGrid& grid);                     // per unit R^2
double GaussMarkovAvar(double tau_s, double tc_s, const ModelGrid& grid);  // per unit q_c^2
double SinusoidAvar(double tau_s, double f0_hz, const ModelGrid& grid);    // per unit A^2
// d GaussMarkovAvar / d ln T_c, in closed form (a fit's Jacobian; accurate to a few ulp of
// GaussMarkovAvar, where central differences keep ~1e-10 of it).
double GaussMarkovAvarDlnTc(double tau_s, double tc_s, const ModelGrid& grid);
// d SinusoidAvar / d ln f0, in closed form.
double SinusoidAvarDlnF0(double tau_s, double f0_hz, const ModelGrid& grid);

}  // namespace mocapnoise
