// Analyze(): channels -> Hampel -> stability curves (+ PSD, pair statistics).

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>

#include "analysis/job_progress.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "util/format.h"
#include "util/parallel.h"

namespace mocapnoise {

GoodnessOfFit FitGoodness(const FitResult& fit, int n_tau) {
  GoodnessOfFit g;
  const bool gls = fit.weights == FitWeights::kGls;
  g.statistic = gls ? "gls_objective" : "deviance";
  g.value = gls ? fit.summary.objective : fit.summary.deviance;
  g.dof = n_tau - fit.summary.parameters;
  if (g.dof < 1 || !std::isfinite(g.value)) return g;
  g.p_value = 1.0 - RegularizedGammaP(0.5 * g.dof, 0.5 * std::max(0.0, g.value));
  g.describes_curve = g.p_value >= 0.01;
  return g;
}
bool AnalysisSpec::IsValid(std::string* error) const {
  if (estimators.empty()) {
    if (error) *error = "at least one estimator is needed";
    return false;
  }
  if (!curve.IsValid(error) || !hampel.IsValid(error)) return false;
  if (min_valid_samples < 3) {
    if (error) *error = "min_valid_samples must be >= 3";
    return false;
  }
  if (!static_check.IsValid(error)) return false;
  if (dynamic && !dynamic->IsValid(error)) return false;
  return true;
}

std::string_view ChannelStatusName(ChannelStatus s) {
  switch (s) {
    case ChannelStatus::kOk:
      return "ok";
    case ChannelStatus::kNoValidSamples:
      return "no_valid_samples";
    case ChannelStatus::kTooFewSamples:
      return "too_few_samples";
    case ChannelStatus::kTooShortToFit:
      return "too_short_to_fit";
  }
  return "ok";
}

namespace {

std::string Fmt(double v) { return util::FormatNumber("%.3g", v); }

std::string Percent(double fraction) { return util::FormatNumber("%.3g %%", 100 * fraction); }

// The unit of a channel: its marker's or column's own, else the recording's.
std::string ChannelUnit(const Recording& rec, const std::string& name) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name) return c.unit;
  }
  for (const MarkerTrack& m : rec.markers) {
    if (!m.unit.empty() && name.size() == m.label.size() + 2 && name.starts_with(m.label) &&
        name[m.label.size()] == '.') {
      return m.unit;
    }
  }
  return rec.unit;
}

// The Hampel options of one channel: the sigma floor from the data's own resolution.
HampelOptions ChannelHampel(const Recording& rec, const std::vector<double>& values,
                            const std::string& name, const AnalysisSpec& spec, ChannelResult& ch) {
  HampelOptions h = spec.hampel;
  if (!h.enabled) {
    ch.hampel_floor_source = "off";
    return h;
  }
  if (!h.floor_from_data) {
    ch.hampel_floor_source = "given";
  } else {
    // The file's resolution of this channel's values, else the channel's own smallest step.
    double q = rec.resolution;
    bool stated = rec.resolution_stated;
    for (const SignalColumn& c : rec.columns) {
      if (c.name == name) {
        q = c.resolution;
        stated = false;
      }
    }
    if (!(q > 0)) {
      q = SmallestStep(values);
      stated = false;
    }
    ch.hampel_floor_source = stated ? "scale factor" : "smallest step";
    h.sigma_floor = q / std::sqrt(12.0);
  }
  ch.hampel_floor = h.sigma_floor;
  return h;
}

// The longest stretch of samples with no gap inside (phase intervals).
int64_t LongestGapFreeRun(const PhaseData& d) {
  if (!d.has_gaps()) return std::max<int64_t>(0, d.phase_points() - 1);
  int64_t best = 0, run = 0;
  for (int64_t i = 0; i + 1 < d.phase_points(); ++i) {
    run = d.SpanOk(i, i + 1) ? run + 1 : 0;
    best = std::max(best, run);
  }
  return best;
}

// The fit of one channel's octave curve (docs/method.md §3), or its status when it is too short.
void FitChannel(const AnalysisSpec& spec, const CurveOptions& curve_options, const PhaseData& data,
                const std::optional<PsdResult>& psd, double tau0, NoiseIdCache* ids,
                ProgressSink& sink, ChannelResult& ch) {
  // Fit on the octave curve up to Stable32's OADEV stop ratio N/4: the last octave constrains
  // the longest correlation times (T_c <= tau_max / 2).
  std::vector<int64_t> octave;
  for (int64_t m = 1; m <= std::max<int64_t>(1, data.phase_points() / 4); m *= 2) {
    octave.push_back(m);
  }
  std::vector<DeviationPoint> curve;
  for (const auto& [e, points] : ch.curves) {  // reuse the requested curve when it is this one
    std::vector<int64_t> have;
    for (const DeviationPoint& p : points) have.push_back(p.m);
    if (e == spec.fit_estimator && have == octave) curve = points;
  }
  if (curve.empty()) curve = ComputeCurve(data, spec.fit_estimator, octave, curve_options, ids);
  FitData fd = FitDataFromCurve(curve, tau0, data.phase_points());
  AddLowFrequencyPeriodogram(data, &fd);
  if (int(fd.tau_s.size()) < 7) {
    ch.status = ChannelStatus::kTooShortToFit;
    ch.reason = "too short to fit: " + std::to_string(fd.tau_s.size()) + " octave taus from " +
                std::to_string(ch.valid) +
                " valid samples (a fit needs 7 up to N/4, i.e. 256 valid samples)";
    // Enough samples, but scattered: each tau's terms need 2m gap-free samples.
    if (ch.valid >= 256 && data.has_gaps()) {
      const int64_t run = LongestGapFreeRun(data);
      ch.reason = "too short to fit: gaps leave " + std::to_string(fd.tau_s.size()) +
                  " octave taus with terms although " + std::to_string(ch.valid) + " of " +
                  std::to_string(ch.samples) + " samples are valid: the longest gap-free run is " +
                  std::to_string(run) +
                  " samples, and an octave tau of m samples needs runs of 2m (a fit needs 7 "
                  "octave taus, m up to 64)";
    }
    return;
  }
  FitOptions fo = *spec.fit;
  if (fo.f0_seeds_hz.empty() && psd) {
    for (const SpectralPeak& pk : psd->peaks) fo.f0_seeds_hz.push_back(pk.f_hz);
  }
  ch.fit = FitNoiseModel(fd, fo, &sink);
  ch.fit_tau_s = fd.tau_s;
  if (ch.fit->summary.usable()) {
    ch.goodness_of_fit = FitGoodness(*ch.fit, int(fd.tau_s.size()));
    if (!ch.goodness_of_fit->describes_curve) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "the fitted model does not describe the curve (goodness of fit p = %.2g, "
                    "%s %.3g on %d degrees of freedom)",
                    ch.goodness_of_fit->p_value, ch.goodness_of_fit->statistic.c_str(),
                    ch.goodness_of_fit->value, ch.goodness_of_fit->dof);
      ch.warnings.push_back(ch.name + ": " + buf);
    }
  }
}

// The dynamic ADEV of the cleaned channel (docs/method.md §12).
DynamicResult DynamicChannel(const std::vector<double>& values, const Recording& rec,
                             const AnalysisSpec& spec, const CurveOptions& curve_options,
                             const HampelOptions& hampel, std::span<const int64_t> replaced,
                             ProgressSink& sink) {
  const DynamicPlan plan = PlanDynamic(*spec.dynamic, int64_t(values.size()), rec.rate_hz);
  DynamicResult d;
  d.plan = plan;
  d.window_s = double(plan.window_samples) / rec.rate_hz;
  d.step_s = double(plan.step_samples) / rec.rate_hz;
  d.windows = ComputeDynamicWindows(values, rec.rate_hz, spec.data_type, spec.estimators, spec.taus,
                                    curve_options, plan, &sink);
  // TOTDEV's EDF at short tau is about twice the spread seen between windows (measured), which
  // would make the test see changes in stationary noise: test the first other estimator.
  const auto tested = std::find_if(spec.estimators.begin(), spec.estimators.end(),
                                   [](Estimator e) { return e != Estimator::kTotdev; });
  FindChangePoints(plan, rec.rate_hz,
                   tested != spec.estimators.end() ? *tested : spec.estimators.front(),
                   spec.dynamic->false_alarm, d);
  const int64_t k = HampelHalfWindow(rec.rate_hz, int64_t(values.size()), hampel);
  d.gross_events = GroupGrossEvents(replaced, rec.rate_hz, k, &d.gross_events_total);
  return d;
}

// `given`: the channel's values, taken over from the recording; null: copied from it.
ChannelResult AnalyzeChannel(const Recording& rec, const std::string& name,
                             std::vector<double>* given, const AnalysisSpec& spec,
                             const CurveOptions& curve_options, double tau0, ProgressSink& sink) {
  ChannelResult ch;
  ch.name = name;
  ch.unit = ChannelUnit(rec, name);
  ch.data_type = spec.data_type;
  std::vector<double> values = given ? std::move(*given) : ExtractChannel(rec, name);
  ch.samples = int64_t(values.size());
  for (double v : values) ch.valid += std::isnan(v) ? 0 : 1;
  if (ch.valid == 0) {
    ch.status = ChannelStatus::kNoValidSamples;
    ch.reason = "no valid samples: only gaps (every sample is NaN)";
    return ch;
  }
  if (ch.valid < spec.min_valid_samples) {
    ch.status = ChannelStatus::kTooFewSamples;
    ch.reason = std::to_string(ch.valid) + " valid samples; an Allan variance needs at least " +
                std::to_string(spec.min_valid_samples) + " valid samples";
    return ch;
  }
  const HampelOptions hampel = ChannelHampel(rec, values, name, spec, ch);
  std::vector<int64_t> replaced;
  ch.hampel_replaced =
      HampelFilter(values, rec.rate_hz, hampel, spec.dynamic ? &replaced : nullptr);
  if (double(ch.hampel_replaced) > spec.hampel_warn_fraction * double(ch.valid)) {
    ch.warnings.push_back(name + ": the Hampel filter replaced " +
                          Percent(double(ch.hampel_replaced) / double(ch.valid)) +
                          " of the valid samples (floor " + Fmt(ch.hampel_floor) + " " + ch.unit +
                          " from the " + ch.hampel_floor_source +
                          "): more than outliers; check the data or --hampel");
  }
  std::optional<PsdResult> psd;
  if (spec.psd || spec.fit) psd = WelchPsd(values, rec.rate_hz, spec.welch);
  if (spec.psd && !psd) {
    ch.warnings.push_back(name + ": no PSD: no segment of " +
                          std::to_string(kWelchMinGapFreeSegment) +
                          " samples (fewer in a short record) is free of gaps; with --resample, "
                          "a longer --max-gap bridges more");
  }
  if (spec.dynamic) {
    ch.dynamic = DynamicChannel(values, rec, spec, curve_options, hampel, replaced, sink);
  }
  // Reuses the channel's storage.
  PhaseData data(std::move(values), spec.data_type, tau0, curve_options.threads);
  NoiseIdCache ids;  // one identification per factor for all the curves below
  for (Estimator e : spec.estimators) {
    if (sink.Cancelled()) throw Cancelled();
    std::vector<int64_t> factors = spec.taus.Factors(e, data.phase_points(), tau0);
    auto curve = ComputeCurve(data, e, factors, curve_options, &ids);
    if (curve.empty()) {
      ch.status = ChannelStatus::kTooFewSamples;
      ch.reason = std::to_string(ch.valid) + " valid samples: too few for a " +
                  std::string(EstimatorName(e)) + " term at the requested taus";
      ch.curves.clear();
      return ch;
    }
    ch.curves.emplace_back(e, std::move(curve));
  }
  if (spec.fit) FitChannel(spec, curve_options, data, psd, tau0, &ids, sink, ch);
  if (spec.psd) ch.psd = std::move(psd);
  return ch;
}

// What Analyze(Recording&&) settles before it takes channels over from the recording: the
// static check and pair statistics read whole tracks, and the series of each channel.
struct Prepared {
  StaticCheck static_check;
  std::optional<PairStats> pair;
  std::vector<std::vector<double>> values;  // per channel; empty: copy from the recording
  std::vector<bool> given;
  std::vector<BodyMotion> bodies;
};

// Channel outcomes into warnings, the static check, the pair statistics; throws when no channel
// gave a curve.
void FinishResult(const Recording& rec, const AnalysisSpec& spec, const Prepared* prepared,
                  AnalysisResult& result) {
  size_t usable = 0;
  std::string reasons;
  for (const ChannelResult& c : result.channels) {
    if (!c.curves.empty()) ++usable;
    if (c.status != ChannelStatus::kOk) {
      result.warnings.push_back(c.name + " " + std::string(ChannelStatusName(c.status)) + ": " +
                                c.reason);
      if (reasons.size() < 300) reasons += (reasons.empty() ? "" : "; ") + c.name + ": " + c.reason;
    }
    result.warnings.insert(result.warnings.end(), c.warnings.begin(), c.warnings.end());
  }
  if (usable == 0) {
    throw InputError(rec.path, FilePosition::None(),
                     "at least one channel with enough valid samples for the requested taus",
                     "none of " + std::to_string(result.channels.size()) + " (" + reasons + ")");
  }
  result.static_check = prepared ? prepared->static_check : CheckStatic(rec, spec.static_check);
  if (result.static_check.verdict == StaticVerdict::kNotStatic && !spec.static_check.allow_motion) {
    result.warnings.push_back("not static: " + result.static_check.reason +
                              " (--allow-motion if the motion is expected)");
  }
  if (prepared) {
    result.pair = prepared->pair;
    result.bodies = prepared->bodies;
  } else if (rec.markers.size() == 2) {
    result.pair = ComputePairStats(rec, 0, 1);
  }
  for (const PoseBody& p : rec.pose_bodies) {  // 6DOF bodies: no markers, no fit_rms
    BodyMotion m;
    m.name = p.name;
    m.mean_rotation = p.mean_rotation;
    m.mean_origin_mm = p.mean_origin_mm;
    m.fitted_frames = p.fitted_frames;
    result.bodies.push_back(std::move(m));
  }
}

void CheckSpec(const Recording& rec, const AnalysisSpec& spec) {
  std::string error;
  if (!spec.IsValid(&error)) throw SpecError("invalid analysis spec: " + error);
  if (spec.fit && !spec.fit->IsValid(&error)) throw SpecError("invalid fit options: " + error);
  if (!(rec.rate_hz > 0)) {
    throw InputError(rec.path, FilePosition::None(), "a positive sample rate", "none");
  }
  if (spec.dynamic) {
    try {  // every channel has the recording's frames: refuse a window that does not fit once
      PlanDynamic(*spec.dynamic, int64_t(rec.frames), rec.rate_hz);
    } catch (const SpecError& e) {
      throw SpecError(rec.path + ": " + e.what());
    }
  }
}

AnalysisResult Run(const Recording& rec, const std::vector<std::string>& names,
                   const AnalysisSpec& spec, Prepared* prepared, ProgressSink& sink) {
  AnalysisResult result;
  result.path = rec.path;
  result.format = RecordingFormatName(rec.format);
  result.unit = rec.unit;
  result.frames = int64_t(rec.frames);
  result.rate_hz = rec.rate_hz;
  result.warnings = rec.warnings;
  result.skipped = rec.skipped;
  result.timing = rec.timing;
  for (const MarkerTrack& m : rec.markers) result.markers.push_back(m.label);

  const double tau0 = 1.0 / rec.rate_hz;
  // Channels are independent: run them on a small pool (each estimator pass is itself
  // multi-threaded, but fits and noise identification are not).
  // One thread budget (spec.threads, 0 = every hardware thread): split between channels
  // analysed at once and the estimator threads of each, unless spec.curve.threads says.
  const int budget = util::ResolveThreads(spec.threads);
  const int channel_threads = std::max(1, std::min<int>(budget, int(names.size())));
  CurveOptions curve_options = spec.curve;
  if (curve_options.threads <= 0) curve_options.threads = std::max(1, budget / channel_threads);
  result.channels.resize(names.size());
  analysis::JobProgress progress(sink, names.size());
  // A failing channel stops the others; the first one in channel order is rethrown.
  util::ParallelFor(names.size(), channel_threads, [&](size_t c) {
    if (sink.Cancelled()) throw Cancelled();
    analysis::ChannelProgress channel_sink(progress, c);
    std::vector<double>* given = prepared && prepared->given[c] ? &prepared->values[c] : nullptr;
    result.channels[c] =
        AnalyzeChannel(rec, names[c], given, spec, curve_options, tau0, channel_sink);
    progress.Report(c, 1.0, names[c]);
  });
  FinishResult(rec, spec, prepared, result);
  return result;
}

// The channels to analyse: spec.channels, where a body's name stands for its seven; with bodies
// and no channels, the bodies' channels.
std::vector<std::string> ChannelNames(const Recording& rec, const AnalysisSpec& spec) {
  if (spec.bodies.empty()) return ResolveChannels(rec, spec.channels);
  std::vector<std::string> requested;
  auto add_body = [&](const BodyDefinition& b) {
    for (std::string& c : BodyChannelNames(b.name)) requested.push_back(std::move(c));
  };
  if (spec.channels.empty()) std::for_each(spec.bodies.begin(), spec.bodies.end(), add_body);
  for (const std::string& c : spec.channels) {
    const auto body = std::find_if(spec.bodies.begin(), spec.bodies.end(),
                                   [&](const BodyDefinition& b) { return b.name == c; });
    if (body != spec.bodies.end()) {
      add_body(*body);
    } else {
      requested.push_back(c);
    }
  }
  return ResolveChannels(rec, requested);
}

}  // namespace

AnalysisResult Analyze(const Recording& rec, const AnalysisSpec& spec, ProgressSink& sink) {
  CheckSpec(rec, spec);
  if (!spec.bodies.empty()) {  // the body channels are added to a copy
    Recording copy = rec;
    return Analyze(std::move(copy), spec, sink);
  }
  return Run(rec, ResolveChannels(rec, spec.channels), spec, nullptr, sink);
}

AnalysisResult Analyze(Recording&& rec, const AnalysisSpec& spec, ProgressSink& sink) {
  CheckSpec(rec, spec);
  Prepared prepared;
  prepared.bodies = AddBodyChannels(rec, spec.bodies);
  const std::vector<std::string> names = ChannelNames(rec, spec);
  prepared.static_check = CheckStatic(rec, spec.static_check);
  if (rec.markers.size() == 2) prepared.pair = ComputePairStats(rec, 0, 1);
  prepared.values.resize(names.size());
  prepared.given.assign(names.size(), false);
  // Derived channels (dist) first, while every axis is still in place. Deferred axes stay in
  // the file: each channel decodes its own when it starts (ExtractChannel), dist included.
  std::vector<std::vector<double>*> storage(names.size());
  for (size_t c = 0; c < names.size(); ++c) {
    storage[c] = ChannelStorage(rec, names[c]);
    if (!storage[c] && !rec.deferred && names[c].starts_with("dist(")) {
      prepared.values[c] = ExtractChannel(rec, names[c]);
      prepared.given[c] = true;
    }
  }
  // A series only one channel reads is taken over, not copied; one read twice is copied.
  for (size_t c = 0; c < names.size(); ++c) {
    if (!storage[c] || std::count(storage.begin(), storage.end(), storage[c]) != 1) continue;
    prepared.values[c] = std::move(*storage[c]);
    storage[c]->clear();
    prepared.given[c] = true;
  }
  return Run(rec, names, spec, &prepared, sink);
}

}  // namespace mocapnoise
