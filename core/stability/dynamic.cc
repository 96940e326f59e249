// Sliding-window curves of the dynamic Allan deviation (docs/method.md §12): each window is its
// own PhaseData through ComputeCurve, the code the whole-channel analysis runs.

#include "mocapnoise/dynamic.h"

#include <cmath>
#include <string>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "util/format.h"
#include "util/parallel.h"

namespace mocapnoise {

namespace {
std::string Seconds(double s) { return util::FormatNumber("%.6g", s) + " s"; }
}  // namespace

bool DynamicOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = "--dynamic: " + why;
    return false;
  };
  if (!(window_s > 0) || !std::isfinite(window_s)) {
    return fail("the window must be a positive number of seconds (WINDOW_S[,STEP_S])");
  }
  const double step = StepS();
  if (!(step > 0) || !std::isfinite(step)) {
    return fail("the step must be a positive number of seconds (got " + Seconds(step) + ")");
  }
  if (step > window_s) {
    return fail("the step (" + Seconds(step) + ") must not exceed the window (" +
                Seconds(window_s) + "): samples between windows would be in none");
  }
  if (!(false_alarm > 0 && false_alarm < 1)) return fail("the false-alarm rate must be in (0, 1)");
  return true;
}

DynamicPlan PlanDynamic(const DynamicOptions& options, int64_t samples, double rate_hz) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError(error);
  const double record_s = double(samples) / rate_hz;
  const std::string record = Seconds(record_s) + " (" + std::to_string(samples) + " samples at " +
                             util::FormatNumber("%.6g", rate_hz) + " Hz)";
  DynamicPlan p;
  p.window_samples = std::llround(std::min(options.window_s * rate_hz, 1e15));
  p.step_samples = std::max<int64_t>(1, std::llround(std::min(options.StepS() * rate_hz, 1e15)));
  if (p.window_samples > samples) {
    throw SpecError("--dynamic: the window (" + Seconds(options.window_s) +
                    ") is longer than the record, " + record);
  }
  if (p.window_samples < kMinDynamicWindowSamples) {
    throw SpecError("--dynamic: the window (" + Seconds(options.window_s) + ") holds " +
                    std::to_string(p.window_samples) + " samples; it needs at least " +
                    std::to_string(kMinDynamicWindowSamples));
  }
  if (p.window_samples > kMaxDynamicOverlap * p.step_samples) {
    throw SpecError("--dynamic: the step (" + Seconds(options.StepS()) + ") is less than 1/" +
                    std::to_string(kMaxDynamicOverlap) + " of the window (" +
                    Seconds(options.window_s) + "); use a longer step");
  }
  p.windows = (samples - p.window_samples) / p.step_samples + 1;
  if (p.windows > kMaxDynamicWindows) {
    throw SpecError("--dynamic: " + std::to_string(p.windows) + " windows over the record, " +
                    record + "; at most " + std::to_string(kMaxDynamicWindows) +
                    " (use a longer step)");
  }
  return p;
}

std::vector<DynamicWindow> ComputeDynamicWindows(std::span<const double> values, double rate_hz,
                                                 DataType type,
                                                 std::span<const Estimator> estimators,
                                                 const TauGrid& taus, const CurveOptions& curve,
                                                 const DynamicPlan& plan, ProgressSink* sink) {
  const double tau0 = 1.0 / rate_hz;
  std::vector<DynamicWindow> windows(size_t(plan.windows));
  CurveOptions one = curve;
  one.threads = 1;  // parallel over windows instead; ComputeCurve's bits do not depend on it
  util::ParallelFor(windows.size(), util::ResolveThreads(curve.threads), [&](size_t w) {
    if (sink && sink->Cancelled()) throw Cancelled();
    DynamicWindow& win = windows[w];
    win.first_sample = int64_t(w) * plan.step_samples;
    win.t_start_s = double(win.first_sample) * tau0;
    win.t_end_s = double(win.first_sample + plan.window_samples) * tau0;
    const auto part = values.subspan(size_t(win.first_sample), size_t(plan.window_samples));
    for (double v : part) win.valid += std::isnan(v) ? 0 : 1;
    if (win.valid < 3) return;  // no Allan term, as analyze's too_few_samples
    const PhaseData data(part, type, tau0, 1);
    NoiseIdCache ids;  // as one analysis of the cut-out: one identification per factor
    for (Estimator e : estimators) {
      auto points = ComputeCurve(data, e, taus.Factors(e, data.phase_points(), tau0), one, &ids);
      if (points.empty()) {  // analyze reports such a stretch too_few_samples, without curves
        win.curves.clear();
        return;
      }
      win.curves.emplace_back(e, std::move(points));
    }
  });
  return windows;
}

}  // namespace mocapnoise
