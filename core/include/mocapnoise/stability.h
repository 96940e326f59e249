#pragma once
// Allan-family deviations, tau grids, equivalent degrees of freedom and confidence bounds.
//
// Conventions (docs/method.md §2): frequency-type input y (the paper's convention: marker position
// is the averaged quantity, deviations in the input unit) or phase-type input x. Internally
// frequency data become phase X_k = tau0 * sum_{i<k} (y_i - y_ref), Nx = N + 1 points, as
// Stable32 does (y_ref = the first valid sample; any constant gives the same differences).
// Every estimator is O(N) per tau and gap-aware: a term that touches a gap is
// dropped and `terms` counts what was used.
//
// Invariants (tested): scaling the data by k scales every deviation by k; adding a constant
// changes nothing; white FM ADEV falls as tau^-1/2.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace mocapnoise {

enum class Estimator { kAdev, kOadev, kMdev, kTdev, kHdev, kOhdev, kTotdev };
enum class DataType { kFrequency, kPhase };

std::string_view EstimatorName(Estimator e);  // "adev", "oadev", ...
std::optional<Estimator> ParseEstimator(std::string_view name);
std::string_view DataTypeName(DataType t);  // "freq", "phase"

// Stable32's stop ratio: the largest averaging factor is Nx/5 (adev, hdev), Nx/4 (oadev,
// mdev, tdev, ohdev) or Nx/2 (totdev), with Nx the number of phase points.
int64_t MaxAveragingFactor(Estimator e, int64_t phase_points);

// A tau grid as the CLI spells it:
//   octave | decade | all | per-decade:N | m:1,2,5,... | s:0.1,1,...
// `decade` is Stable32's 1,2,4,10,20,40,...; `all` is every m up to 100, then a log grid of
// about 400 points per 8 decades, like Stable32's all-tau runs.
struct TauGrid {
  enum class Kind { kOctave, kDecade, kAll, kPerDecade, kFactors, kSeconds };
  Kind kind = Kind::kOctave;
  int per_decade = 10;
  std::vector<double> values;  // factors (m) or seconds

  static std::optional<TauGrid> Parse(std::string_view spec, std::string* error);
  // Averaging factors in increasing order, limited to [1, MaxAveragingFactor(e, Nx)].
  std::vector<int64_t> Factors(Estimator e, int64_t phase_points, double tau0_s) const;
};

// The prepared input of every estimator: phase points plus where the gaps are.
class PhaseData {
 public:
  // `values` are y (frequency) or x (phase); NaN marks a gap. tau0_s > 0. Long inputs are
  // converted in two fixed halves, on two threads unless threads == 1 (the same bits either
  // way).
  PhaseData(std::span<const double> values, DataType type, double tau0_s, int threads = 0);
  // Takes the storage of `values` and converts it in place (no second copy of a long
  // recording; give it capacity size() + 1 to avoid one reallocation).
  PhaseData(std::vector<double>&& values, DataType type, double tau0_s, int threads = 0);

  int64_t phase_points() const { return x_size_; }
  int64_t valid_samples() const { return valid_samples_; }
  double tau0_s() const { return tau0_s_; }
  DataType type() const { return type_; }
  bool has_gaps() const { return has_gaps_; }
  std::span<const double> x() const { return {x_.get(), size_t(x_size_)}; }

  // True if the phase span [a, b] (point indices) touches no gap.
  bool SpanOk(int64_t a, int64_t b) const {
    return !has_gaps_ || bad_prefix_[b + span_shift_] == bad_prefix_[a];
  }
  // Phase mode: point i is valid. Frequency mode: always true (gaps live on intervals).
  bool PointOk(int64_t i) const { return !has_gaps_ || !point_gap_ || !bad_point_[i]; }
  bool point_gaps() const { return point_gap_; }
  // Frequency input with gaps: prefix count of gap intervals (SpanOk's table); else nullptr.
  const uint32_t* interval_gap_prefix() const {
    return has_gaps_ && !point_gap_ ? bad_prefix_.data() : nullptr;
  }

 private:
  void Transform(size_t n, bool two_threads);
  void TransformFrequency(size_t n, bool two_threads);

  DataType type_;
  double tau0_s_;
  // Phase points: a plain owned array (no zero-fill; huge pages for large inputs, see
  // core/util/large_buffer.h).
  std::shared_ptr<double[]> x_;
  int64_t x_size_ = 0;
  bool has_gaps_ = false;
  bool point_gap_ = false;          // phase input: gaps are points
  std::vector<uint8_t> bad_point_;  // phase input
  // Prefix count of gaps: over intervals (frequency input, span_shift_ = 0) or over points
  // (phase input, span_shift_ = 1), so SpanOk is one subtraction.
  std::vector<uint32_t> bad_prefix_;
  int span_shift_ = 0;
  int64_t valid_samples_ = 0;
};

struct VarianceEstimate {
  double variance = 0;  // sigma^2 in (input unit)^2; tdev: x-variance in (unit * s)^2
  int64_t terms = 0;    // squared differences used
};

// One variance at averaging factor m (m >= 1). terms == 0 means no usable term.
VarianceEstimate EstimateVariance(const PhaseData& data, Estimator e, int64_t m);

// The same for many factors at once: overlapping estimators walk the data once in cache-sized
// blocks for all factors, on `threads` threads (0 = every hardware thread; the same bits for
// every value). Same values as EstimateVariance up to the order of floating-point additions.
std::vector<VarianceEstimate> EstimateVariances(const PhaseData& data, Estimator e,
                                                std::span<const int64_t> factors, int threads = 0);

// What the EDF of the unmodified estimators (ADEV, OADEV, HDEV, OHDEV) assumes about the
// phase at the factors m <= 100/(d+1) and alpha <= 0 (Greenhall & Riley's F; beyond those
// factors both are the same, and the modified estimators are unaffected):
//  - kSampled: the data are instantaneous samples of the process (a marker's position every
//    frame; F = infinity). Exact for discrete white FM at m = 1, 2(N-2)/3, and within 3 % of
//    Monte Carlo at m = 2..8 (tests/edf_model_test.cc).
//  - kStable32: the phase averaged over each sample interval (F = m), Greenhall & Riley's
//    choice and Stable32's, which reproduces its tables; for sampled white noise it is 17 %
//    too large at m = 1 and 14 % too small at m = 4, so its bounds cover too little at tau0
//    and too much a few octaves on.
enum class EdfModel { kSampled, kStable32 };
std::string_view EdfModelName(EdfModel m);  // "sampled", "stable32"

struct CurveOptions {
  // Two-sided confidence of the lo/hi bounds (0.683 = Stable32's 1-sigma default).
  double confidence = 0.683;
  // Fix the power-law alpha used for the EDF instead of identifying it.
  std::optional<int> fixed_alpha;
  // Without fixed_alpha: kHeld (default) identifies alpha on the octave grid and holds it from
  // one octave to the next unless the change is significant (NoiseIdCache::DefaultAlpha);
  // kPerTau identifies it at every tau on its own, as Stable32 does (few-point
  // identifications at long tau can then make the EDF jump).
  enum class NoiseIdRule { kHeld, kPerTau };
  NoiseIdRule noise_id = NoiseIdRule::kHeld;
  // The EDF behind the bounds (EdfModel): kSampled fits frame-by-frame data; kStable32
  // reproduces Stable32's bounds.
  EdfModel edf_model = EdfModel::kSampled;
  // Divide TOTDEV by sqrt(1 - a m/Nx) where the identified alpha <= -1 (SP 1065 / Stable32
  // bias correction; a = 0.481 flicker FM, 0.750 random-walk FM). Off reports the raw value.
  bool totdev_bias_correction = false;
  // Worker threads for the estimators (0 = every hardware thread). Results are the same bits
  // for every value (the data are split into fixed parts, not one part per thread); more
  // than two threads do not speed one curve up further.
  int threads = 0;

  bool IsValid(std::string* error) const;
};

struct DeviationPoint {
  int64_t m = 0;
  double tau_s = 0;
  double dev = 0;
  int64_t terms = 0;
  double edf = 0;
  int alpha = 0;  // power-law exponent used for the EDF (S_y ~ f^alpha)
  // false: fixed by the caller, or defaulted to 0 (nothing identifiable up to this tau)
  bool alpha_identified = false;
  double lo = 0, hi = 0;  // confidence bounds on dev
  bool bias_corrected = false;
};

struct NoiseId;
class NoiseIdCache;

// Deviations at every factor in `factors` that has at least one term (others are skipped).
// `ids` (optional) shares the noise identifications between the curves of one PhaseData.
std::vector<DeviationPoint> ComputeCurve(const PhaseData& data, Estimator e,
                                         std::span<const int64_t> factors,
                                         const CurveOptions& options, NoiseIdCache* ids = nullptr);

// ---- statistics used by the curve (exposed for tests) ----

// Greenhall & Riley (PTTI 2003) EDF. d = 2 Allan, 3 Hadamard; F = m (unmodified, kStable32;
// infinity with kSampled where alpha <= 0) or 1 (modified); S = m (overlapping) or 1.
// N = number of phase points.
double GreenhallEdf(int alpha, int d, int64_t m, int64_t n_phase, bool overlapping, bool modified,
                    EdfModel model = EdfModel::kSampled);
// SP 1065 Table 7 for TOTDEV (alpha 0, -1, -2); Table 5 (Howe) for alpha 1 and 2.
double TotdevEdf(int alpha, int64_t m, int64_t n_phase);
double EdfFor(Estimator e, int alpha, int64_t m, int64_t n_phase,
              EdfModel model = EdfModel::kSampled);

// Regularised lower incomplete gamma P(a, x) and the chi-square quantile (nu may be fractional).
double RegularizedGammaP(double a, double x);
double ChiSquareQuantile(double p, double nu);

// Lag-1 autocorrelation noise identification (Riley & Greenhall 2004), with the B1 ratio for
// fewer than 30 decimated points. Returns the integer alpha (clipped to -2..2 for dmax 2,
// -4..2 for dmax 3), or nullopt when not identifiable.
struct NoiseId {
  int alpha = 0;
  double alpha_real = 0;
  bool by_acf = true;
  int64_t points = 0;   // lag-1 ACF: values of the (differenced) series; B1: groups N
  double alpha_se = 0;  // lag-1 ACF: standard error of alpha_real, 2 / ((1 + r1)^2 sqrt(n))
  double b1 = 0;        // B1 path: the measured ratio
  // B1 path, white vs flicker PM: R(n) = MVAR/OAVAR, the boundary between the two (geometric
  // mean of their theoretical ratios) and se(ln R) = sqrt(2/nu_MVAR + 2/nu_OAVAR).
  double rn = 0, rn_bound = 0, rn_se = 0;
};
// dmax = 2 for the Allan family, 3 for Hadamard. Gap samples are left out.
std::optional<NoiseId> IdentifyNoise(const PhaseData& data, int64_t m, int dmax);

// The evidence that the noise is id.alpha rather than `held_alpha`, in standard errors beyond
// the boundary between held_alpha and its neighbour towards id.alpha: lag-1 ACF
// (|alpha_real - held| - 1/2) / se; B1 the distance of ln B1 beyond the geometric mean of the
// two theoretical values over se(ln B1); between white and flicker PM, ln R(n) beyond its
// boundary over se(ln R). -inf when id.alpha == held_alpha.
double ChangeZ(const NoiseId& id, int held_alpha);
// The evidence a change of the held alpha needs (docs/method.md §3): z on its own, or z for
// two neighbouring octaves that both point to the same new alpha, (z1 + z2) / sqrt(2).
inline constexpr double kNoiseChangeZ = 2.0;

// IdentifyNoise results of one PhaseData by (m, dmax), so that the curves of one analysis
// (every estimator, the fit's curve) identify each factor once. One per PhaseData and thread.
class NoiseIdCache {
 public:
  NoiseIdCache();
  ~NoiseIdCache();
  NoiseIdCache(NoiseIdCache&&) noexcept;
  NoiseIdCache& operator=(NoiseIdCache&&) noexcept;

  std::optional<NoiseId> Get(const PhaseData& data, int64_t m, int dmax);
  // The default alpha at factor m: that of the nearest octave 2^k (in log tau), where octave 1
  // takes its own identification and each next octave keeps the alpha of the one below unless
  // the evidence for its own is kNoiseChangeZ (or it has none). nullopt only when nothing is
  // identifiable up to that octave. The same for every tau grid.
  std::optional<int> DefaultAlpha(const PhaseData& data, int64_t m, int dmax);

 private:
  std::map<std::pair<int64_t, int>, std::optional<NoiseId>> ids_;
  std::map<int, std::vector<std::optional<int>>> held_;  // by dmax, octave k = 0, 1, ...
  // Gap-free data: every 2^level_k_-th phase point (level 0 is the data itself, not copied),
  // so that successive octaves read contiguous arrays of halving size.
  std::unique_ptr<double[]> level_;
  int64_t level_points_ = 0;
  int level_k_ = 0;
};

}  // namespace mocapnoise
