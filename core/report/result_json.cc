#include "mocapnoise/report/result_json.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mocapnoise/report/analysis_csv.h"
#include "mocapnoise/report/model_json.h"

namespace mocapnoise::report {

using nlohmann::json;

namespace {
json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// At most this many points of a channel's spectrum in the JSON (a 2^14-sample Welch segment
// has 8193 bins).
constexpr int kSpectrumPoints = 256;

// The Welch density decimated for size: bins 1 .. n-1 grouped into bands of equal width in
// log f, each given as its mean frequency and mean density (unit^2/Hz); low bins narrower than
// a band stay single. DC is left out (each segment's mean is removed).
json SpectrumJson(const PsdResult& psd) {
  const size_t n = psd.density.size();
  std::vector<double> f_hz, density;
  const double ratio = n > 2 ? std::pow(static_cast<double>(n - 1), 1.0 / kSpectrumPoints) : 2;
  double edge = 1;
  for (size_t lo = 1; lo < n;) {
    edge *= ratio;
    const size_t hi = std::max(lo + 1, std::min(n, static_cast<size_t>(std::ceil(edge))));
    double f = 0, d = 0;
    for (size_t k = lo; k < hi; ++k) {
      f += static_cast<double>(k) * psd.df_hz;
      d += psd.density[k];
    }
    f_hz.push_back(f / static_cast<double>(hi - lo));
    density.push_back(d / static_cast<double>(hi - lo));
    lo = hi;
  }
  return {{"f_hz", f_hz}, {"density", density}};
}

}  // namespace

json StaticCheckToJson(const StaticCheck& c) {
  json j = {{"verdict", std::string(StaticVerdictName(c.verdict))},
            {"allow_motion", c.allow_motion}};
  if (!c.reason.empty()) j["reason"] = c.reason;
  if (c.verdict == StaticVerdict::kNotChecked) return j;  // no positions: no mm fields
  j["limit_mm"] = c.limit_mm;
  j["max_displacement_mm"] = Finite(c.max_displacement_mm);
  j["worst_marker"] = c.worst_marker;
  j["block_s"] = 0.1;
  json markers = json::array();
  for (const MarkerMotion& m : c.markers) {
    markers.push_back({{"label", m.label},
                       {"valid", m.valid},
                       {"displacement_mm", Finite(m.displacement_mm)},
                       {"drift_mm_per_s", Finite(m.drift_mm_per_s)},
                       {"excursion_mm", Finite(m.excursion_mm)}});
  }
  j["markers"] = markers;
  if (c.bodies.empty()) return j;  // the orientation figures only where there are bodies
  j["limit_mrad"] = c.limit_mrad;
  j["max_rotation_mrad"] = Finite(c.max_rotation_mrad);
  j["worst_body"] = c.worst_body;
  json bodies = json::array();
  for (const BodyStillness& b : c.bodies) {
    json jb = {{"name", b.name},
               {"valid", b.valid},
               {"displacement_mrad", Finite(b.displacement_mrad)},
               {"drift_mrad_per_s", Finite(b.drift_mrad_per_s)},
               {"excursion_mrad", Finite(b.excursion_mrad)},
               {"origin_moved_mm", Finite(b.origin_moved_mm)}};
    if (b.moved_to_frame > 0 || b.moved_from_frame > 0) {
      jb["moved_frames"] = {b.moved_from_frame, b.moved_to_frame};
    }
    bodies.push_back(jb);
  }
  j["bodies"] = bodies;
  return j;
}

namespace {

json TimingToJson(const SampleTiming& t) {
  json j = {{"column", t.column},
            {"unit", t.unit},
            {"intervals", t.intervals},
            {"median_interval_s", Finite(t.median_interval_s)},
            {"mean_interval_s", Finite(t.mean_interval_s)},
            {"min_interval_s", Finite(t.min_interval_s)},
            {"max_interval_s", Finite(t.max_interval_s)},
            {"off_grid", t.off_grid},
            {"long_intervals", t.long_intervals},
            {"missing_samples", t.missing_samples}};
  j["resampled_hz"] = t.resampled_hz ? json(*t.resampled_hz) : json(nullptr);
  if (!t.method.empty()) j["method"] = t.method;
  return j;
}
// One channel's curves: {estimator: [points]}.
json CurvesJson(const std::vector<std::pair<Estimator, std::vector<DeviationPoint>>>& curves) {
  json out = json::object();
  for (const auto& [e, points] : curves) {
    json arr = json::array();
    for (const DeviationPoint& p : points) {
      // Without an EDF (too few terms) there are no bounds: null, not a lower bound of 0.
      const bool bounded = p.edf > 0 && std::isfinite(p.edf);
      arr.push_back({{"m", p.m},
                     {"tau_s", p.tau_s},
                     {"dev", p.dev},
                     {"terms", p.terms},
                     {"edf", bounded ? Finite(p.edf) : json(nullptr)},
                     {"alpha", p.alpha},
                     {"alpha_identified", p.alpha_identified},
                     {"lo", bounded ? Finite(p.lo) : json(nullptr)},
                     {"hi", bounded ? Finite(p.hi) : json(nullptr)},
                     {"bias_corrected", p.bias_corrected}});
    }
    out[std::string(EstimatorName(e))] = arr;
  }
  return out;
}

json DynamicJson(const DynamicResult& d) {
  json windows = json::array();
  for (const DynamicWindow& w : d.windows) {
    windows.push_back({{"t_start_s", w.t_start_s},
                       {"t_end_s", w.t_end_s},
                       {"valid", w.valid},
                       {"curves", CurvesJson(w.curves)}});
  }
  json changes = json::array();
  for (const ChangePoint& c : d.change_points) {
    changes.push_back({{"t_s", c.t_s},
                       {"tau_s", c.tau_s},
                       {"m", c.m},
                       {"ratio", Finite(c.ratio)},
                       {"z", Finite(c.z)},
                       {"taus_s", c.taus_s}});
  }
  json events = json::array();
  for (const GrossEvent& g : d.gross_events) {
    events.push_back({{"t_start_s", g.t_start_s}, {"t_end_s", g.t_end_s}, {"samples", g.samples}});
  }
  return {{"window_s", d.window_s},
          {"step_s", d.step_s},
          {"window_samples", d.plan.window_samples},
          {"step_samples", d.plan.step_samples},
          {"change_test",
           {{"estimator", std::string(EstimatorName(d.tested))},
            {"false_alarm", d.false_alarm},
            {"min_edf", kMinChangeEdf},
            {"tests", d.tests},
            {"z_threshold", Finite(d.z_threshold)}}},
          {"windows", windows},
          {"change_points", changes},
          {"gross_events", events},
          {"gross_events_total", d.gross_events_total}};
}
// The rigid bodies' reference shapes and mean poses (docs/method.md §14).
json BodiesJson(const std::vector<BodyMotion>& bodies) {
  json out = json::array();
  for (const BodyMotion& b : bodies) {
    json shape = json::object();
    for (size_t i = 0; i < b.markers.size(); ++i) shape[b.markers[i]] = b.shape_mm[i];
    std::vector<std::string> channels = BodyChannelNames(b.name);
    if (b.markers.empty()) channels.pop_back();  // a 6DOF export's body: no NAME.fit_rms
    json sets = json::array();
    for (const VisibleSet& v : b.visible_sets) {
      sets.push_back(
          {{"markers", v.markers},
           {"frames", v.frames},
           {"orientation_noise_gain_predicted", v.predicted_gain},
           {"orientation_noise_gain_measured",
            {Finite(v.measured_gain[0]), Finite(v.measured_gain[1]), Finite(v.measured_gain[2])}},
           {"origin_noise_gain_predicted", v.origin_predicted_gain},
           {"origin_noise_gain_measured",
            {Finite(v.origin_measured_gain[0]), Finite(v.origin_measured_gain[1]),
             Finite(v.origin_measured_gain[2])}},
           {"measured_pairs", v.measured_pairs}});
    }
    out.push_back({{"name", b.name},
                   {"markers", b.markers},
                   {"shape_mm", shape},
                   {"mean_rotation", b.mean_rotation},
                   {"mean_origin_mm", b.mean_origin_mm},
                   {"fitted_frames", b.fitted_frames},
                   {"partial_frames", b.partial_frames},
                   {"fit_rms_mm", Finite(b.overall_fit_rms_mm)},
                   {"shape_iterations", b.shape_iterations},
                   {"min_markers", b.markers.empty() ? json(nullptr) : json(b.min_markers)},
                   {"below_min_frames", b.below_min_frames},
                   {"collinear_frames", b.collinear_frames},
                   {"visible_sets", sets},
                   {"channels", channels}});
  }
  return out;
}
}  // namespace

json AnalysisToJson(const AnalysisResult& r) {
  const double tau0 = r.rate_hz > 0 ? 1.0 / r.rate_hz : 1.0;
  json j;
  j["schema"] = "mocapnoise.analysis/1";
  j["input"] = {{"path", r.path},       {"format", r.format},   {"frames", r.frames},
                {"rate_hz", r.rate_hz}, {"markers", r.markers}, {"unit", r.unit}};
  if (r.timing) j["input"]["timing"] = TimingToJson(*r.timing);
  j["warnings"] = r.warnings;
  j["static_check"] = StaticCheckToJson(r.static_check);
  json skipped = json::array();
  for (const SkippedChannel& s : r.skipped) {
    skipped.push_back({{"name", s.name}, {"unit", s.unit}, {"reason", s.reason}});
  }
  j["skipped_channels"] = skipped;
  json channels = json::array();
  for (const ChannelResult& c : r.channels) {
    json ch = {{"name", c.name},
               {"unit", c.unit},
               {"samples", c.samples},
               {"valid", c.valid},
               {"hampel_replaced", c.hampel_replaced},
               {"data_type", std::string(DataTypeName(c.data_type))},
               {"status", std::string(ChannelStatusName(c.status))},
               {"reason", c.reason.empty() ? json(nullptr) : json(c.reason)},
               {"hampel_floor", Finite(c.hampel_floor)},
               {"hampel_floor_source", c.hampel_floor_source},
               {"warnings", c.warnings}};
    ch["curves"] = CurvesJson(c.curves);
    // Each curve's unit: the channel's, unit·s for TDEV (unit/s for phase-type data's others),
    // as the CSV's unit column and the plot's axis.
    json curve_units = json::object();
    for (const auto& [e, points] : c.curves) {
      curve_units[std::string(EstimatorName(e))] = DeviationUnit(
          c.unit, std::string(DataTypeName(c.data_type)), std::string(EstimatorName(e)));
    }
    ch["curve_units"] = curve_units;
    if (c.psd) {
      json peaks = json::array();
      for (const SpectralPeak& p : c.psd->peaks) {
        peaks.push_back(
            {{"f_hz", p.f_hz}, {"amplitude", p.amplitude}, {"significance", p.significance}});
      }
      ch["psd"] = {{"df_hz", c.psd->df_hz},
                   {"segments", c.psd->segments},
                   {"peaks", peaks},
                   {"spectrum", SpectrumJson(*c.psd)}};
    } else {
      ch["psd"] = nullptr;
    }
    ch["fit"] = c.fit ? FitToJson(c, *c.fit, tau0) : json(nullptr);
    if (c.dynamic) ch["dynamic"] = DynamicJson(*c.dynamic);  // only when asked: schema unchanged
    channels.push_back(ch);
  }
  j["channels"] = channels;
  // With --body, and for the bodies of a 6DOF export.
  if (!r.bodies.empty()) j["bodies"] = BodiesJson(r.bodies);
  if (r.pair) {
    const PairStats& p = *r.pair;
    j["pair"] = {{"markers", {p.marker_a, p.marker_b}},
                 {"axis", std::string(1, p.axis)},
                 {"samples", p.samples},
                 {"mu1", p.mu1},
                 {"sigma1", p.sigma1},
                 {"mu2", p.mu2},
                 {"sigma2", p.sigma2},
                 {"cov12", p.cov12},
                 {"rho12", p.rho12},
                 {"mu_L", p.mu_L},
                 {"sigma_L", p.sigma_L},
                 {"mu_e", p.mu_e},
                 {"sigma_A1", p.sigma_A1},
                 {"sigma_A2", p.sigma_A2},
                 {"sigma_B", p.sigma_B},
                 {"sigma_C", p.sigma_C}};
  } else {
    j["pair"] = nullptr;
  }
  return j;
}

}  // namespace mocapnoise::report
