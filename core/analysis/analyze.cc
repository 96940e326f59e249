// Analyze(): channels -> Hampel -> stability curves (+ PSD, pair statistics).

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "util/parallel.h"

namespace mocapnoise {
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
  return true;
}

namespace {

// The job's fraction done: the mean of its channels' fractions, reported to the caller's sink
// only when it grows (channels run in parallel and each reports its own fit's progress).
class JobProgress {
 public:
  JobProgress(ProgressSink& sink, size_t channels) : sink_(sink), fraction_(channels, 0.0) {}
  void Report(size_t channel, double fraction, std::string_view stage) {
    std::lock_guard<std::mutex> lock(mu_);
    double& f = fraction_[channel];
    if (!(fraction > f)) return;
    total_ += std::min(fraction, 1.0) - f;
    f = std::min(fraction, 1.0);
    const double job = total_ / double(fraction_.size());
    if (job > reported_) {
      reported_ = job;
      sink_.Progress(job, stage);
    }
  }
  bool Cancelled() const { return sink_.Cancelled(); }

 private:
  ProgressSink& sink_;
  std::mutex mu_;
  std::vector<double> fraction_;
  double total_ = 0, reported_ = 0;
};

// What one channel's analysis (its fit) sees as its sink.
class ChannelProgress final : public ProgressSink {
 public:
  ChannelProgress(JobProgress& job, size_t channel) : job_(job), channel_(channel) {}
  // The fit reaching 1 is not the channel done (its result is still assembled): cap below 1.
  void Progress(double fraction, std::string_view stage) override {
    job_.Report(channel_, std::min(fraction, kFitShare), stage);
  }
  bool Cancelled() const override { return job_.Cancelled(); }

 private:
  static constexpr double kFitShare = 0.99;
  JobProgress& job_;
  size_t channel_;
};

ChannelResult AnalyzeChannel(const Recording& rec, const std::string& name,
                             const AnalysisSpec& spec, const CurveOptions& curve_options,
                             double tau0, ProgressSink& sink) {
  ChannelResult ch;
  ch.name = name;
  ch.unit = rec.unit;
  ch.data_type = spec.data_type;
  std::vector<double> values = ExtractChannel(rec, name);
  ch.samples = int64_t(values.size());
  for (double v : values) ch.valid += std::isnan(v) ? 0 : 1;
  if (ch.valid == 0) {
    throw InputError(rec.path, FilePosition::None(), "valid samples in channel " + name,
                     "only gaps (every sample is NaN)");
  }
  if (ch.valid < spec.min_valid_samples) {
    throw InputError(
        rec.path, FilePosition::None(),
        "at least " + std::to_string(spec.min_valid_samples) + " valid samples in channel " + name,
        std::to_string(ch.valid));
  }
  ch.hampel_replaced = HampelFilter(values, rec.rate_hz, spec.hampel);
  std::optional<PsdResult> psd;
  if (spec.psd || spec.fit) psd = WelchPsd(values, rec.rate_hz, spec.welch);
  // Reuses the channel's storage.
  PhaseData data(std::move(values), spec.data_type, tau0, curve_options.threads);
  NoiseIdCache ids;  // one identification per factor for all the curves below
  for (Estimator e : spec.estimators) {
    if (sink.Cancelled()) throw Cancelled();
    std::vector<int64_t> factors = spec.taus.Factors(e, data.phase_points(), tau0);
    auto curve = ComputeCurve(data, e, factors, curve_options, &ids);
    if (curve.empty()) {
      throw InputError(rec.path, FilePosition::None(),
                       "enough samples in channel " + name + " for a " +
                           std::string(EstimatorName(e)) + " term at the requested taus",
                       std::to_string(ch.valid) + " valid samples");
    }
    ch.curves.emplace_back(e, std::move(curve));
  }
  if (spec.fit) {
    // Fit on the octave curve (docs/method.md §3) up to Stable32's OADEV stop ratio N/4: the last
    // octave constrains the longest correlation times (T_c <= tau_max / 2).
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
    if (curve.empty()) {
      curve = ComputeCurve(data, spec.fit_estimator, octave, curve_options, &ids);
    }
    FitData fd = FitDataFromCurve(curve, tau0, data.phase_points());
    FitOptions fo = *spec.fit;
    if (fo.f0_seeds_hz.empty() && psd) {
      for (const SpectralPeak& pk : psd->peaks) fo.f0_seeds_hz.push_back(pk.f_hz);
    }
    if (int(fd.tau_s.size()) < 7) {
      throw InputError(rec.path, FilePosition::None(),
                       "a channel long enough to fit (at least 7 octave taus up to N/4, i.e. "
                       "256 valid samples) in " +
                           name,
                       std::to_string(fd.tau_s.size()) + " taus from " + std::to_string(ch.valid) +
                           " valid samples");
    }
    ch.fit = FitNoiseModel(fd, fo, &sink);
    ch.fit_tau_s = fd.tau_s;
  }
  if (spec.psd) ch.psd = std::move(psd);
  return ch;
}

}  // namespace

AnalysisResult Analyze(const Recording& rec, const AnalysisSpec& spec, ProgressSink& sink) {
  std::string error;
  if (!spec.IsValid(&error)) throw SpecError("invalid analysis spec: " + error);
  if (spec.fit && !spec.fit->IsValid(&error)) throw SpecError("invalid fit options: " + error);
  if (!(rec.rate_hz > 0)) {
    throw InputError(rec.path, FilePosition::None(), "a positive sample rate", "none");
  }
  AnalysisResult result;
  result.path = rec.path;
  result.format = RecordingFormatName(rec.format);
  result.unit = rec.unit;
  result.frames = int64_t(rec.frames);
  result.rate_hz = rec.rate_hz;
  result.warnings = rec.warnings;
  for (const MarkerTrack& m : rec.markers) result.markers.push_back(m.label);

  const std::vector<std::string> names = ResolveChannels(rec, spec.channels);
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
  JobProgress progress(sink, names.size());
  // A failing channel stops the others; the first one in channel order is rethrown.
  util::ParallelFor(names.size(), channel_threads, [&](size_t c) {
    if (sink.Cancelled()) throw Cancelled();
    ChannelProgress channel_sink(progress, c);
    result.channels[c] = AnalyzeChannel(rec, names[c], spec, curve_options, tau0, channel_sink);
    progress.Report(c, 1.0, names[c]);
  });
  if (rec.markers.size() == 2) result.pair = ComputePairStats(rec.markers[0], rec.markers[1]);
  return result;
}

}  // namespace mocapnoise
