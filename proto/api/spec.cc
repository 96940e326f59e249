#include "mocapnoise/api/spec.h"

namespace mocapnoise::api {

v1::AnalysisSpec SpecToProto(const report::SpecArgs& a, std::optional<double> rate_hz) {
  report::BuildSpec(a);
  v1::AnalysisSpec s;
  s.set_channels(a.channels);
  s.set_estimators(a.estimators);
  s.set_taus(a.taus);
  s.set_data_type(a.data_type);
  s.set_hampel(a.hampel);
  s.set_confidence(a.confidence);
  s.set_psd(a.psd);
  s.set_totdev_bias_correction(a.totdev_bias_correction);
  s.set_fit(a.fit);
  s.set_weights(a.weights);
  if (a.gm) s.set_gm(*a.gm);
  if (a.sin) s.set_sin(*a.sin);
  s.set_bootstrap(a.bootstrap);
  s.set_seed(a.seed);
  if (a.alpha) s.set_alpha(*a.alpha);
  if (rate_hz) s.set_rate_hz(*rate_hz);
  s.set_allow_motion(a.allow_motion);
  s.set_static_limit_mm(a.static_limit_mm);
  s.set_static_limit_mrad(a.static_limit_mrad);
  s.set_unit(a.unit);
  s.set_model_outputs(a.model_outputs);
  if (a.resample_hz) s.set_resample_hz(*a.resample_hz);
  s.set_max_gap_s(a.max_gap_s);
  s.set_dynamic(a.dynamic);
  for (const std::string& b : a.bodies) s.add_bodies(b);
  s.set_body_min_markers(a.body_min_markers);
  s.set_edf(a.edf);
  return s;
}

report::SpecArgs SpecArgsFromProto(const v1::AnalysisSpec& s) {
  report::SpecArgs a;
  a.channels = s.channels();
  if (!s.estimators().empty()) a.estimators = s.estimators();
  if (!s.taus().empty()) a.taus = s.taus();
  if (!s.data_type().empty()) a.data_type = s.data_type();
  if (!s.hampel().empty()) a.hampel = s.hampel();
  if (s.has_confidence()) a.confidence = s.confidence();
  a.psd = s.psd();
  a.totdev_bias_correction = s.totdev_bias_correction();
  if (!s.fit().empty()) a.fit = s.fit();
  if (!s.weights().empty()) a.weights = s.weights();
  if (s.has_gm()) a.gm = s.gm();
  if (s.has_sin()) a.sin = s.sin();
  if (s.has_bootstrap()) a.bootstrap = s.bootstrap();
  if (s.has_seed()) a.seed = s.seed();
  if (s.has_alpha()) a.alpha = s.alpha();
  a.allow_motion = s.allow_motion();
  if (s.has_static_limit_mm()) a.static_limit_mm = s.static_limit_mm();
  if (s.has_static_limit_mrad()) a.static_limit_mrad = s.static_limit_mrad();
  a.unit = s.unit();
  a.model_outputs = s.model_outputs();
  if (s.has_resample_hz()) a.resample_hz = s.resample_hz();
  if (s.has_max_gap_s()) a.max_gap_s = s.max_gap_s();
  a.dynamic = s.dynamic();
  a.bodies.assign(s.bodies().begin(), s.bodies().end());
  if (!s.body_min_markers().empty()) a.body_min_markers = s.body_min_markers();
  if (!s.edf().empty()) a.edf = s.edf();
  return a;
}

}  // namespace mocapnoise::api
