// Dynamic ADEV cost on a 9 h, 120 Hz channel (3 888 000 samples) against the whole-channel
// analysis of the same channel in the same run (octave OADEV with noise identification and
// EDF bounds), in CPU seconds of this thread (one thread each: the machine is shared), best of
// REPEATS. Usage: dynamic_timing [WINDOW_S] [STEP_S] [REPEATS]. Prints one JSON line.

#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "mocapnoise/dynamic.h"
#include "mocapnoise/simulate.h"
#include "thread_cpu_time.h"

namespace {
double Now() { return ThreadCpuSeconds(); }
}  // namespace

int main(int argc, char** argv) {
  using namespace mocapnoise;
  DynamicOptions opt;
  opt.window_s = argc > 1 ? std::stod(argv[1]) : 600;
  if (argc > 2) opt.step_s = std::stod(argv[2]);
  const int repeats = argc > 3 ? std::stoi(argv[3]) : 3;
  const double rate_hz = 120;
  const int64_t n = 9 * 3600 * 120;
  NoiseModel model;  // a static marker: white, flicker and random walk in mm
  model.h_0 = 2e-4;
  model.h_m1 = 1e-6;
  model.h_m2 = 1e-7;
  const std::vector<double> y = SimulateSeries(model, n, 1 / rate_hz, 9);
  CurveOptions curve;
  curve.threads = 1;
  const TauGrid octave;
  const Estimator oadev[] = {Estimator::kOadev};
  const DynamicPlan plan = PlanDynamic(opt, n, rate_hz);
  double whole = 1e300, dynamic = 1e300;
  size_t points = 0, changes = 0;
  for (int r = 0; r < repeats; ++r) {
    double t0 = Now();
    const PhaseData data(y, DataType::kFrequency, 1 / rate_hz, 1);
    NoiseIdCache ids;
    points = ComputeCurve(data, Estimator::kOadev,
                          octave.Factors(Estimator::kOadev, data.phase_points(), 1 / rate_hz),
                          curve, &ids)
                 .size();
    whole = std::min(whole, Now() - t0);
    t0 = Now();
    DynamicResult d;
    d.plan = plan;
    d.windows = ComputeDynamicWindows(y, rate_hz, DataType::kFrequency, oadev, octave, curve, plan,
                                      nullptr);
    FindChangePoints(plan, rate_hz, Estimator::kOadev, opt.false_alarm, d);
    dynamic = std::min(dynamic, Now() - t0);
    changes = d.change_points.size();
  }
  std::printf(
      "{\"samples\": %lld, \"window_s\": %g, \"step_s\": %g, \"windows\": %lld, "
      "\"whole_channel_s\": %.4f, \"whole_channel_taus\": %zu, \"dynamic_s\": %.4f, "
      "\"dynamic_over_whole\": %.2f, \"change_points\": %zu}\n",
      static_cast<long long>(n), opt.window_s, opt.StepS(), static_cast<long long>(plan.windows),
      whole, points, dynamic, dynamic / whole, changes);
}
