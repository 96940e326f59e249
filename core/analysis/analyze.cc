// Analyze(): channels -> Hampel -> stability curves (+ PSD, pair statistics).

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "util/parallel.h"

namespace mocapnoise {
namespace {

const MarkerTrack* FindMarker(const Recording& rec, std::string_view label) {
  for (const MarkerTrack& m : rec.markers) {
    if (m.label == label) return &m;
  }
  return nullptr;
}

std::string KnownNames(const Recording& rec) {
  std::string s;
  for (const MarkerTrack& m : rec.markers) s += (s.empty() ? "" : ", ") + m.label;
  for (const SignalColumn& c : rec.columns) s += (s.empty() ? "" : ", ") + c.name;
  if (s.size() > 200) s = s.substr(0, 200) + "...";
  return s;
}

[[noreturn]] void UnknownChannel(const Recording& rec, const std::string& name,
                                 const std::string& why) {
  throw InputError(rec.path, FilePosition::None(),
                   "a channel LABEL.x|y|z, LABEL, dist(A,B) or a column name (" + why +
                       "; known: " + KnownNames(rec) + ")",
                   "'" + name + "'");
}

}  // namespace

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

std::vector<std::string> DefaultChannels(const Recording& rec) {
  std::vector<std::string> out;
  for (const MarkerTrack& m : rec.markers) {
    for (const char* axis : {".x", ".y", ".z"}) out.push_back(m.label + axis);
  }
  if (rec.markers.size() == 2) {
    out.push_back("dist(" + rec.markers[0].label + "," + rec.markers[1].label + ")");
  }
  for (const SignalColumn& c : rec.columns) out.push_back(c.name);
  return out;
}

namespace {
// A copy with room for one more element: PhaseData appends the extra phase point in place.
std::vector<double> CopyWithSlack(const std::vector<double>& v) {
  std::vector<double> out;
  out.reserve(v.size() + 1);
  out.assign(v.begin(), v.end());
  return out;
}
}  // namespace

std::vector<double> ExtractChannel(const Recording& rec, const std::string& name) {
  for (const SignalColumn& c : rec.columns) {
    if (c.name == name) return CopyWithSlack(c.values);
  }
  if (name.starts_with("dist(") && name.ends_with(")")) {
    std::string inner = name.substr(5, name.size() - 6);
    size_t comma = inner.find(',');
    if (comma == std::string::npos) UnknownChannel(rec, name, "dist() takes two markers");
    auto trim = [](std::string s) {
      while (!s.empty() && s.front() == ' ') s.erase(s.begin());
      while (!s.empty() && s.back() == ' ') s.pop_back();
      return s;
    };
    const MarkerTrack* a = FindMarker(rec, trim(inner.substr(0, comma)));
    const MarkerTrack* b = FindMarker(rec, trim(inner.substr(comma + 1)));
    if (!a || !b) UnknownChannel(rec, name, "no such marker");
    // Euclidean distance (METHOD §1.5 item 3: differences, not sums).
    std::vector<double> d;
    d.reserve(rec.frames + 1);
    d.resize(rec.frames);
    for (size_t f = 0; f < rec.frames; ++f) {
      if (a->valid(f) && b->valid(f)) {
        d[f] = std::sqrt((a->x[f] - b->x[f]) * (a->x[f] - b->x[f]) +
                         (a->y[f] - b->y[f]) * (a->y[f] - b->y[f]) +
                         (a->z[f] - b->z[f]) * (a->z[f] - b->z[f]));
      } else {
        d[f] = std::numeric_limits<double>::quiet_NaN();
      }
    }
    return d;
  }
  size_t dot = name.rfind('.');
  if (dot != std::string::npos && dot + 2 == name.size()) {
    char axis = name.back();
    const MarkerTrack* m = FindMarker(rec, name.substr(0, dot));
    if (m && (axis == 'x' || axis == 'y' || axis == 'z')) {
      return CopyWithSlack(axis == 'x' ? m->x : axis == 'y' ? m->y : m->z);
    }
  }
  UnknownChannel(rec, name, "not found");
}

PairStats ComputePairStats(const MarkerTrack& a, const MarkerTrack& b) {
  PairStats s;
  s.marker_a = a.label;
  s.marker_b = b.label;
  const size_t n = a.x.size();
  // Axis of largest mean separation: the paper's Table 1 is one-dimensional along the bar.
  const std::vector<double>* ax[3] = {&a.x, &a.y, &a.z};
  const std::vector<double>* bx[3] = {&b.x, &b.y, &b.z};
  long double sep[3] = {0, 0, 0};
  int64_t both = 0;
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    ++both;
    for (int k = 0; k < 3; ++k) sep[k] += (*ax[k])[f] - (*bx[k])[f];
  }
  s.samples = both;
  if (both < 2) return s;
  int axis = 0;
  for (int k = 1; k < 3; ++k) {
    if (std::abs(double(sep[k])) > std::abs(double(sep[axis]))) axis = k;
  }
  s.axis = char('x' + axis);
  // Two-pass moments over frames where both are valid.
  long double m1 = 0, m2 = 0, mL = 0;
  std::vector<double> len;
  len.reserve(size_t(both));
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    m1 += (*ax[axis])[f];
    m2 += (*bx[axis])[f];
    double dx = a.x[f] - b.x[f], dy = a.y[f] - b.y[f], dz = a.z[f] - b.z[f];
    len.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
    mL += len.back();
  }
  m1 /= both;
  m2 /= both;
  mL /= both;
  long double v1 = 0, v2 = 0, c12 = 0, vL = 0;
  size_t i = 0;
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    long double d1 = (*ax[axis])[f] - m1, d2 = (*bx[axis])[f] - m2, dl = len[i++] - mL;
    v1 += d1 * d1;
    v2 += d2 * d2;
    c12 += d1 * d2;
    vL += dl * dl;
  }
  const double dof = double(both - 1);
  s.mu1 = double(m1);
  s.mu2 = double(m2);
  s.sigma1 = std::sqrt(double(v1) / dof);
  s.sigma2 = std::sqrt(double(v2) / dof);
  s.cov12 = double(c12) / dof;
  s.rho12 = s.sigma1 > 0 && s.sigma2 > 0 ? s.cov12 / (s.sigma1 * s.sigma2) : 0.0;
  s.mu_L = double(mL);
  s.sigma_L = std::sqrt(double(vL) / dof);
  s.mu_e = std::abs(s.mu1 - s.mu2);
  s.sigma_A1 = s.sigma1 * std::sqrt(2.0);
  s.sigma_A2 = s.sigma2 * std::sqrt(2.0);
  s.sigma_B = std::sqrt(s.sigma1 * s.sigma1 + s.sigma2 * s.sigma2);  // corrected (§1.5 item 4)
  s.sigma_C = std::sqrt(std::max(0.0, s.sigma1 * s.sigma1 + s.sigma2 * s.sigma2 - 2 * s.cov12));
  return s;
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
  for (Estimator e : spec.estimators) {
    if (sink.Cancelled()) throw Cancelled();
    std::vector<int64_t> factors = spec.taus.Factors(e, data.phase_points(), tau0);
    auto curve = ComputeCurve(data, e, factors, curve_options);
    if (curve.empty()) {
      throw InputError(rec.path, FilePosition::None(),
                       "enough samples in channel " + name + " for a " +
                           std::string(EstimatorName(e)) + " term at the requested taus",
                       std::to_string(ch.valid) + " valid samples");
    }
    ch.curves.emplace_back(e, std::move(curve));
  }
  if (spec.fit) {
    // Fit on the octave curve (METHOD §3) up to Stable32's OADEV stop ratio N/4: the last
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
    if (curve.empty()) curve = ComputeCurve(data, spec.fit_estimator, octave, curve_options);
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
  if (!spec.IsValid(&error)) throw std::invalid_argument("invalid analysis spec: " + error);
  if (spec.fit && !spec.fit->IsValid(&error))
    throw std::invalid_argument("invalid fit options: " + error);
  if (!(rec.rate_hz > 0)) {
    throw InputError(rec.path, FilePosition::None(), "a positive sample rate", "none");
  }
  AnalysisResult result;
  result.path = rec.path;
  result.format = rec.format;
  result.unit = rec.unit;
  result.frames = int64_t(rec.frames);
  result.rate_hz = rec.rate_hz;
  result.warnings = rec.warnings;
  for (const MarkerTrack& m : rec.markers) result.markers.push_back(m.label);

  std::vector<std::string> names =
      spec.channels.empty() ? DefaultChannels(rec) : std::vector<std::string>{};
  for (const std::string& c : spec.channels) {
    // "LABEL" alone means its three axes.
    if (FindMarker(rec, c)) {
      for (const char* axis : {".x", ".y", ".z"}) names.push_back(c + axis);
    } else {
      names.push_back(c);
    }
  }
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
