#pragma once
// Dynamic Allan deviation (Galleani & Tavella, "The dynamic Allan variance", IEEE TUFFC 56(3),
// 2009): the chosen estimators in sliding windows of one channel, and the times where the noise
// level at some tau changes significantly (docs/method.md §12).
//
// Each window is analysed exactly as `analyze` analyses that stretch cut out as its own file:
// its own PhaseData (gap-aware), tau grid, noise identification and EDF bounds, through
// ComputeCurve. Only the Hampel filter runs once over the whole channel, so a window edge that
// a gross event straddles can differ from the cut-out file within one Hampel half-window.
// Cost: (window / step) x the whole-channel curve, O(N log N) for the octave grid; the windows
// run in parallel.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mocapnoise/stability.h"

namespace mocapnoise {

class ProgressSink;

struct DynamicOptions {
  double window_s = 0;
  // Default window_s / 4: a change is located to a quarter window, and each sample is in four
  // windows (the cost is window / step times one whole-channel curve).
  std::optional<double> step_s;
  // Family-wise false-alarm probability of the change-point test for one channel (Bonferroni
  // over every window pair and tau tested).
  double false_alarm = 0.01;

  double StepS() const { return step_s ? *step_s : window_s / 4; }
  bool IsValid(std::string* error) const;
};

// At most this many windows per channel, and window / step at most kMaxDynamicOverlap: the
// cost stays within kMaxDynamicOverlap whole-channel curves.
inline constexpr int64_t kMaxDynamicWindows = 20000;
inline constexpr int64_t kMaxDynamicOverlap = 16;
// A window needs this many samples (a few octaves of tau).
inline constexpr int64_t kMinDynamicWindowSamples = 16;

// The windows of a record in samples: starts 0, step, 2 step, ... while a whole window fits (a
// tail shorter than one step is in no window's start).
struct DynamicPlan {
  int64_t window_samples = 0;
  int64_t step_samples = 0;
  int64_t windows = 0;
};
// Throws SpecError (naming --dynamic, the window, the record) when the window is longer than
// the record, shorter than kMinDynamicWindowSamples, or the limits above are exceeded.
DynamicPlan PlanDynamic(const DynamicOptions& options, int64_t samples, double rate_hz);

struct DynamicWindow {
  int64_t first_sample = 0;
  int64_t valid = 0;  // valid samples in the window
  double t_start_s = 0, t_end_s = 0;
  // Empty when the window has too few valid samples for any term.
  std::vector<std::pair<Estimator, std::vector<DeviationPoint>>> curves;
};

// A significant change of the noise level: window B (starting at or after t_s) against window
// A (ending at or before t_s), at the tau where the evidence is largest.
struct ChangePoint {
  double t_s = 0;              // the boundary between the two windows
  double tau_s = 0;            // tau of the largest |z|
  int64_t m = 0;               // its averaging factor
  double ratio = 0;            // dev after / dev before at tau_s
  double z = 0;                // signed: > 0 the noise grew
  std::vector<double> taus_s;  // every tau at which this change is significant
};

// Samples the Hampel filter replaced, grouped into events (replacements less than one Hampel
// half-window apart belong to one event).
struct GrossEvent {
  double t_start_s = 0, t_end_s = 0;  // first and last replaced sample
  int64_t first_sample = 0;
  int64_t samples = 0;  // replaced samples in the event
};
inline constexpr size_t kMaxGrossEvents = 1000;  // listed; the total is always counted

struct DynamicResult {
  DynamicPlan plan;
  double window_s = 0, step_s = 0;  // as realised in samples
  Estimator tested = Estimator::kOadev;
  double false_alarm = 0;
  int64_t tests = 0;       // (window pair, tau) cells tested
  double z_threshold = 0;  // Bonferroni |z| above which a cell is significant
  std::vector<DynamicWindow> windows;
  std::vector<ChangePoint> change_points;
  std::vector<GrossEvent> gross_events;  // the first kMaxGrossEvents
  int64_t gross_events_total = 0;
};

// The windows' curves. `values` are the channel after cleaning (NaN = gap); each window is
// curved on curve.threads threads (0 = all) over windows, one estimator thread each (the same
// bits as any other thread count). Throws Cancelled when `sink` says so.
std::vector<DynamicWindow> ComputeDynamicWindows(std::span<const double> values, double rate_hz,
                                                 DataType type,
                                                 std::span<const Estimator> estimators,
                                                 const TauGrid& taus, const CurveOptions& curve,
                                                 const DynamicPlan& plan, ProgressSink* sink);

// The change-point test on the curves of `estimator` (docs/method.md §12): each window against
// the first one that does not overlap it, at every tau both have with an EDF of at least
// kMinChangeEdf; F = AVAR_B / AVAR_A against F(edf_B, edf_A) by Paulson's normal
// approximation, Bonferroni over all cells at family-wise `false_alarm`; significant cells
// less than one window apart form one change point. Fills tests, z_threshold, change_points.
inline constexpr double kMinChangeEdf = 10;
void FindChangePoints(const DynamicPlan& plan, double rate_hz, Estimator estimator,
                      double false_alarm, DynamicResult& result);

// Paulson's normal approximation of F(nu1, nu2) (Abramowitz & Stegun 26.6.15), signed: z of
// F = var_b / var_a, > 0 when var_b is larger, each tail taken from its own side.
double VarianceChangeZ(double var_b, double nu_b, double var_a, double nu_a);

// `replaced` sample indices (increasing) into events; gap_samples is the Hampel half-window.
std::vector<GrossEvent> GroupGrossEvents(std::span<const int64_t> replaced, double rate_hz,
                                         int64_t gap_samples, int64_t* total);

}  // namespace mocapnoise
