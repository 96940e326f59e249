// MapNoise: the noise of many static markers against their mean positions.

#include "mocapnoise/noise_map.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "mocapnoise/error.h"
#include "mocapnoise/stability.h"
#include "util/format.h"

namespace mocapnoise {

namespace {

// The curve point at tau (the grid was the taus asked for, rounded to whole frames).
const DeviationPoint* PointAt(const std::vector<DeviationPoint>& curve, double tau_s,
                              double tau0_s) {
  for (const DeviationPoint& p : curve) {
    if (std::abs(p.tau_s - tau_s) <= 0.5 * tau0_s) return &p;
  }
  return nullptr;
}

std::array<double, 3> MeanPosition(const MarkerTrack& m, int64_t* valid) {
  std::array<double, 3> sum{0, 0, 0};
  *valid = 0;
  for (size_t k = 0; k < m.flags.size(); ++k) {
    if (!m.valid(k)) continue;
    sum[0] += m.x[k];
    sum[1] += m.y[k];
    sum[2] += m.z[k];
    ++*valid;
  }
  for (double& s : sum) s /= double(std::max<int64_t>(*valid, 1));
  return sum;
}

double MillimetresPer(const std::string& unit) {
  if (unit == "mm") return 1;
  if (unit == "cm") return 10;
  if (unit == "m") return 1000;
  return 0;
}

// Millimetres per unit of rec's markers; throws for a file without markers or in no length.
double MappableMillimetresPer(const Recording& rec) {
  if (rec.markers.empty()) {  // a 6DOF export: its bodies have no place to map (issue 15)
    throw InputError(rec.path, FilePosition::None(),
                     "marker positions (noisemap maps markers; a 6DOF export's bodies are not "
                     "mapped: analyze it)",
                     "a file with no markers");
  }
  const double mm = MillimetresPer(rec.unit);
  if (mm == 0) {
    throw InputError(rec.path, FilePosition::None(), "marker positions in mm, cm or m",
                     "unit '" + rec.unit + "'");
  }
  return mm;
}

}  // namespace

namespace {

// The fitted h_-2, or 0 where the fit does not see it: otherwise a map without a random walk
// names a "worst place" for spurious 1e-9 values.
double SeenRandomWalk(const FitResult& fit) {
  const bool seen = !fit.detectability.empty() && fit.detectability[0] >= kNotSeenDetectability;
  return seen ? fit.model.h_m2 : 0;
}
}  // namespace

NoiseMapSpread SpreadOf(const std::vector<double>& values) {
  NoiseMapSpread s;
  if (values.empty()) return s;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  s.min = sorted.front();
  s.max = sorted.back();
  const size_t n = sorted.size();
  s.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  s.ratio = s.min > 0 ? s.max / s.min : 0;
  s.worst = size_t(std::max_element(values.begin(), values.end()) - values.begin());
  s.best = size_t(std::min_element(values.begin(), values.end()) - values.begin());
  return s;
}

namespace {

// A tau longer than the recording allows gives no place a deviation: said as such, not as "no
// marker with a deviation at every tau" (issue 15). Frequency data: N + 1 phase points, and the
// estimator's stop ratio (MaxAveragingFactor).
void CheckTausReach(const Recording& rec, Estimator estimator, const std::vector<double>& taus_s) {
  const int64_t longest_m =
      std::max<int64_t>(MaxAveragingFactor(estimator, int64_t(rec.frames) + 1), 1);
  for (double t : taus_s) {
    if (std::llround(t * rec.rate_hz) <= longest_m) continue;
    throw InputError(
        rec.path, FilePosition::None(),
        "--at taus up to " + util::FormatNumber("%g", double(longest_m) / rec.rate_hz) +
            " s: the " + std::string(EstimatorName(estimator)) + " of " +
            std::to_string(rec.frames) + " frames at " + util::FormatNumber("%g", rec.rate_hz) +
            " Hz reaches no further (Stable32's stop ratio)",
        "--at " + util::FormatNumber("%g", t) + " s, longer than this recording allows");
  }
}

// With several files, a warning names its file ("not static: marker B moved ..." of which
// place?), as the place labels and the exit-6 line do.
std::string NamedFor(const Recording& rec, const std::string& warning, bool several) {
  if (!several || warning.starts_with(rec.path + ": ")) return warning;
  return rec.path + ": " + warning;
}

}  // namespace

NoiseMap MapNoise(const std::vector<Recording>& recordings, const AnalysisSpec& spec_in,
                  const std::vector<double>& taus_s, ProgressSink& sink) {
  if (recordings.empty()) throw SpecError("noise map: no recording");
  if (taus_s.empty()) throw SpecError("noise map: no tau (--at)");
  for (double t : taus_s) {
    if (!(t > 0) || !std::isfinite(t)) {
      throw SpecError("noise map: --at takes positive taus in s (got " +
                      util::FormatNumber("%g", t) + ")");
    }
  }
  NoiseMap map;
  map.estimator = std::string(EstimatorName(spec_in.estimators.front()));
  if (map.estimator == "tdev") map.unit = "mm·s";  // TDEV = tau MDEV / sqrt(3) (IEEE 1139)
  map.taus_s.resize(taus_s.size());
  const bool several = recordings.size() > 1;
  for (const Recording& rec : recordings) {
    const double mm = MappableMillimetresPer(rec);
    CheckTausReach(rec, spec_in.estimators.front(), taus_s);
    AnalysisSpec spec = spec_in;
    spec.bodies.clear();
    spec.channels.clear();
    spec.taus.kind = TauGrid::Kind::kSeconds;
    spec.taus.values = taus_s;
    std::vector<const MarkerTrack*> used;
    for (const MarkerTrack& m : rec.markers) {
      int64_t valid = 0;
      MeanPosition(m, &valid);
      if (valid == 0) {
        map.warnings.push_back(rec.path + ": marker " + m.label + " has no valid frame");
        map.incomplete.push_back(map.warnings.back());
        continue;
      }
      used.push_back(&m);
      for (const char* axis : {".x", ".y", ".z"}) spec.channels.push_back(m.label + axis);
    }
    if (used.empty()) continue;
    const AnalysisResult r = Analyze(rec, spec, sink);
    for (const std::string& w : r.warnings) map.warnings.push_back(NamedFor(rec, w, several));
    map.static_checks.emplace_back(rec.path, r.static_check);
    if (!r.skipped.empty()) {
      map.incomplete.push_back(rec.path + ": " + std::to_string(r.skipped.size()) +
                               " channel(s) skipped");
    }
    const double tau0_s = 1 / rec.rate_hz;
    for (size_t i = 0; i < used.size(); ++i) {
      NoiseMapPlace p;
      p.label = several ? rec.path + ":" + used[i]->label : used[i]->label;
      p.source = rec.path;
      p.mean_mm = MeanPosition(*used[i], &p.valid);
      for (double& v : p.mean_mm) v *= mm;
      bool complete = true;
      double h0 = 0, hm2 = 0;
      bool fitted = spec.fit.has_value();
      p.adev_axes_mm.assign(taus_s.size(), {0, 0, 0});
      for (int a = 0; a < 3; ++a) {
        const ChannelResult& ch = r.channels.at(3 * i + size_t(a));
        if (ch.status != ChannelStatus::kOk || ch.curves.empty()) {
          complete = false;
          break;
        }
        for (size_t t = 0; t < taus_s.size(); ++t) {
          const double asked = std::max(1.0, std::round(taus_s[t] / tau0_s)) * tau0_s;
          const DeviationPoint* pt = PointAt(ch.curves.front().second, asked, tau0_s);
          if (!pt) {
            complete = false;
            break;
          }
          p.adev_axes_mm[t][size_t(a)] = mm * pt->dev;
          map.taus_s[t] = pt->tau_s;
        }
        if (ch.fit && ch.fit->summary.usable()) {
          h0 += mm * mm * ch.fit->model.h_0 / 3;
          hm2 += mm * mm * SeenRandomWalk(*ch.fit) / 3;
        } else {
          fitted = false;
        }
      }
      if (!complete) {
        map.warnings.push_back(p.label +
                               ": left out of the map (an axis has no deviation at "
                               "every --at tau)");
        map.incomplete.push_back(map.warnings.back());
        continue;
      }
      for (const auto& axes : p.adev_axes_mm) {
        p.adev_mm.push_back(
            std::sqrt((axes[0] * axes[0] + axes[1] * axes[1] + axes[2] * axes[2]) / 3));
      }
      if (fitted) {
        p.h_0 = h0;
        p.h_m2 = hm2;
      }
      map.places.push_back(std::move(p));
    }
  }
  if (map.places.size() < 2) {
    throw InputError(recordings.front().path, FilePosition::None(),
                     "at least 2 static markers with a deviation at every --at tau for a noise map",
                     std::to_string(map.places.size()));
  }
  for (size_t t = 0; t < taus_s.size(); ++t) {
    std::vector<double> v;
    for (const NoiseMapPlace& p : map.places) v.push_back(p.adev_mm[t]);
    map.adev.push_back(SpreadOf(v));
  }
  const bool all_fitted = std::all_of(map.places.begin(), map.places.end(),
                                      [](const NoiseMapPlace& p) { return p.h_0.has_value(); });
  if (all_fitted) {
    std::vector<double> h0, hm2;
    for (const NoiseMapPlace& p : map.places) {
      h0.push_back(*p.h_0);
      hm2.push_back(*p.h_m2);
    }
    map.h_0 = SpreadOf(h0);
    map.h_m2 = SpreadOf(hm2);
  } else if (spec_in.fit) {
    map.warnings.push_back("some places have no usable fit: no h_0 / h_-2 spread");
  }
  return map;
}

}  // namespace mocapnoise
