#include "mocapnoise/report/model_json.h"

#include <cmath>
#include <set>

#include "mocapnoise/error.h"
#include "mocapnoise/report/physical.h"

namespace mocapnoise::report {

using nlohmann::json;

namespace {
json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json Pair(const Interval& i) { return json::array({Finite(i.lo), Finite(i.hi)}); }

// The units of the coefficients of a channel in `unit`: a compound unit is bracketed before a
// power ("(°/s)^2 s", not "°/s^2 s", which reads as an acceleration), and a dimensionless
// channel (no unit) gives "s", "1/s", "1".
json CoefficientUnits(const std::string& unit) {
  const bool compound = unit.find_first_of("/ *^") != std::string::npos;
  const std::string base = compound ? "(" + unit + ")" : unit;
  const std::string squared = unit.empty() ? "" : base + "^2";
  auto times = [](const std::string& a, const std::string& b) {
    return a.empty() ? b : a + " " + b;
  };
  auto per = [](const std::string& a, const std::string& b) {
    return (a.empty() ? std::string("1") : a) + "/" + b;
  };
  const std::string plain = unit.empty() ? std::string("1") : unit;
  return {{"h_m2", per(squared, "s")},    {"h_m1", squared.empty() ? "1" : squared},
          {"h_0", times(squared, "s")},   {"h_1", times(squared, "s^2")},
          {"h_2", times(squared, "s^3")}, {"drift", per(base, "s")},
          {"qc", per(base, "s^0.5")},     {"tc_s", "s"},
          {"amplitude", plain},           {"f0_hz", "Hz"},
          {"model_curve.dev", plain}};
}

double Number(const json& j, const std::string& key, const std::string& where) {
  if (!j.contains(key)) return 0.0;
  const json& v = j.at(key);
  if (!v.is_number()) throw SpecError(where + key + " must be a number, got " + v.dump());
  return v.get<double>();
}
}  // namespace

json ModelToJson(const NoiseModel& m) {
  json j = {{"h_m2", m.h_m2}, {"h_m1", m.h_m1}, {"h_0", m.h_0},
            {"h_1", m.h_1},   {"h_2", m.h_2},   {"drift", m.drift}};
  json gm = json::array(), sn = json::array();
  for (const auto& g : m.gauss_markov) gm.push_back({{"qc", g.qc}, {"tc_s", g.tc_s}});
  for (const auto& s : m.sinusoids) sn.push_back({{"amplitude", s.amplitude}, {"f0_hz", s.f0_hz}});
  j["gauss_markov"] = gm;
  j["sinusoids"] = sn;
  return j;
}

NoiseModel ModelFromJson(const json& in) {
  const json* j = &in;
  if (in.contains("channels")) {
    j = nullptr;
    for (const auto& ch : in["channels"]) {
      if (ch.contains("fit") && ch["fit"].is_object()) {
        j = &ch["fit"];
        break;
      }
    }
    if (!j) throw SpecError("the analysis JSON has no fitted channel (run analyze --fit)");
  } else if (in.contains("fit")) {
    j = &in["fit"];
  }
  if (!j->is_object()) throw SpecError("a model must be a JSON object");
  static const std::set<std::string> known = {
      "h_m2", "h_m1", "h_0", "h_1", "h_2", "drift", "gauss_markov", "sinusoids",
      // fields of a fit object that are not model parameters
      "method", "weights", "estimator", "gm", "sin", "ci95", "deviance", "bic", "termination",
      "evaluations", "seconds", "model_curve", "components", "message", "parameters",
      "structures_tried", "physical", "units", "goodness_of_fit", "terms"};
  for (auto it = j->begin(); it != j->end(); ++it) {
    if (!known.count(it.key())) throw SpecError("unknown model field '" + it.key() + "'");
  }
  NoiseModel m;
  m.h_m2 = Number(*j, "h_m2", "");
  m.h_m1 = Number(*j, "h_m1", "");
  m.h_0 = Number(*j, "h_0", "");
  m.h_1 = Number(*j, "h_1", "");
  m.h_2 = Number(*j, "h_2", "");
  m.drift = Number(*j, "drift", "");
  if (j->contains("gauss_markov")) {
    size_t k = 0;
    for (const auto& g : j->at("gauss_markov")) {
      std::string where = "gauss_markov[" + std::to_string(k++) + "].";
      if (!g.contains("qc") || !g.contains("tc_s")) throw SpecError(where + " needs qc and tc_s");
      m.gauss_markov.push_back({Number(g, "qc", where), Number(g, "tc_s", where)});
    }
  }
  if (j->contains("sinusoids")) {
    size_t k = 0;
    for (const auto& s : j->at("sinusoids")) {
      std::string where = "sinusoids[" + std::to_string(k++) + "].";
      if (!s.contains("amplitude") || !s.contains("f0_hz"))
        throw SpecError(where + " needs amplitude and f0_hz");
      m.sinusoids.push_back({Number(s, "amplitude", where), Number(s, "f0_hz", where)});
    }
  }
  std::string error;
  if (!m.IsValid(&error)) throw SpecError("invalid model: " + error);
  return m;
}

namespace {

// fit.terms[]: every term the fit kept, with its detectability and each parameter's
// estimate and 95 % interval (null without intervals).
json Terms(const FitResult& f) {
  auto det = [&](size_t i) {
    return i < f.detectability.size() ? Finite(f.detectability[i]) : json(nullptr);
  };
  auto param = [&](const char* name, double v, const Interval* ci) {
    return json{
        {"name", name}, {"value", Finite(v)}, {"ci95", f.has_ci && ci ? Pair(*ci) : json(nullptr)}};
  };
  json out = json::array();
  const struct {
    const char* kind;
    const char* param;
    double value;
    const Interval* ci;
  } power[] = {{"random_walk", "h_m2", f.model.h_m2, &f.ci_h_m2},
               {"flicker", "h_m1", f.model.h_m1, &f.ci_h_m1},
               {"white", "h_0", f.model.h_0, &f.ci_h_0},
               {"blue", "h_1", f.model.h_1, &f.ci_h_1},
               {"violet", "h_2", f.model.h_2, &f.ci_h_2},
               {"drift", "drift", f.model.drift, &f.ci_drift}};
  for (size_t i = 0; i < 6; ++i) {
    if (!(power[i].value > 0)) continue;
    out.push_back(
        {{"kind", power[i].kind},
         {"name", power[i].kind},
         {"detectability", det(i)},
         {"parameters", json::array({param(power[i].param, power[i].value, power[i].ci)})}});
  }
  for (size_t k = 0; k < f.model.gauss_markov.size(); ++k) {
    const auto& g = f.model.gauss_markov[k];
    const bool c = k < f.ci_gauss_markov.size();
    out.push_back(
        {{"kind", "gauss_markov"},
         {"name", "gauss_markov_" + std::to_string(k + 1)},
         {"detectability", det(6 + k)},
         {"parameters",
          json::array({param("qc", g.qc, c ? &f.ci_gauss_markov[k].first : nullptr),
                       param("tc_s", g.tc_s, c ? &f.ci_gauss_markov[k].second : nullptr)})}});
  }
  for (size_t k = 0; k < f.model.sinusoids.size(); ++k) {
    const auto& sn = f.model.sinusoids[k];
    const bool c = k < f.ci_sinusoids.size();
    out.push_back(
        {{"kind", "sinusoid"},
         {"name", "sinusoid_" + std::to_string(k + 1)},
         {"detectability", det(6 + f.model.gauss_markov.size() + k)},
         {"parameters",
          json::array({param("amplitude", sn.amplitude, c ? &f.ci_sinusoids[k].first : nullptr),
                       param("f0_hz", sn.f0_hz, c ? &f.ci_sinusoids[k].second : nullptr)})}});
  }
  return out;
}

}  // namespace

json FitToJson(const ChannelResult& ch, const FitResult& f, double tau0_s) {
  json j = ModelToJson(f.model);
  j["method"] = std::string(FitMethodName(f.method));
  j["weights"] = std::string(FitWeightsName(f.weights));
  j["estimator"] = "oadev";
  j["gm"] = f.gm;
  j["sin"] = f.sin;
  j["physical"] = PhysicalJson(f.model, tau0_s);
  if (f.has_ci) {
    json ci = {{"h_m2", Pair(f.ci_h_m2)}, {"h_m1", Pair(f.ci_h_m1)}, {"h_0", Pair(f.ci_h_0)},
               {"h_1", Pair(f.ci_h_1)},   {"h_2", Pair(f.ci_h_2)},   {"drift", Pair(f.ci_drift)}};
    json gm = json::array(), sn = json::array();
    for (const auto& [q, t] : f.ci_gauss_markov) gm.push_back({{"qc", Pair(q)}, {"tc_s", Pair(t)}});
    for (const auto& [a, fr] : f.ci_sinusoids)
      sn.push_back({{"amplitude", Pair(a)}, {"f0_hz", Pair(fr)}});
    ci["gauss_markov"] = gm;
    ci["sinusoids"] = sn;
    j["ci95"] = ci;
  } else {
    j["ci95"] = nullptr;
  }
  j["deviance"] = Finite(f.summary.deviance);
  j["bic"] = Finite(f.summary.bic);
  j["parameters"] = f.summary.parameters;
  j["termination"] = std::string(FitTerminationName(f.summary.termination));
  if (!f.summary.message.empty()) j["message"] = f.summary.message;
  j["evaluations"] = f.summary.evaluations;
  json tried = json::array();
  for (const auto& c : f.candidates) {
    tried.push_back({{"gm", c.gm},
                     {"sin", c.sin},
                     {"bic", Finite(c.bic)},
                     {"score", Finite(c.score)},
                     {"sane", c.sane}});
  }
  j["structures_tried"] = tried;
  j["terms"] = Terms(f);
  j["seconds"] = f.summary.seconds;
  // The model on a dense grid (20 taus a decade) for plots, and per component.
  json curve = json::array();
  if (!ch.fit_tau_s.empty() && f.summary.usable()) {
    ModelGrid grid;
    grid.tau0_s = tau0_s;
    std::vector<double> tau;
    const double lo = ch.fit_tau_s.front(), hi = ch.fit_tau_s.back();
    for (int k = 0;; ++k) {
      double m = std::round(lo / tau0_s * std::pow(10.0, k / 20.0));
      double t = m * tau0_s;
      if (t > hi * 1.0001) break;
      if (tau.empty() || t > tau.back()) tau.push_back(t);
    }
    auto total = TotalAvar(f.model, tau, grid);
    for (size_t i = 0; i < tau.size(); ++i)
      curve.push_back({{"tau_s", tau[i]}, {"dev", std::sqrt(total[i])}});
    json comps = json::object();
    for (const auto& c : ComponentAvar(f.model, tau, grid)) {
      json arr = json::array();
      for (double v : c.avar) arr.push_back(std::sqrt(v));
      comps[c.name] = arr;
    }
    j["components"] = {{"tau_s", tau}, {"dev", comps}};
  }
  j["model_curve"] = curve;
  j["units"] = CoefficientUnits(ch.unit);
  if (ch.goodness_of_fit) {
    j["goodness_of_fit"] = {{"p_value", Finite(ch.goodness_of_fit->p_value)},
                            {"dof", ch.goodness_of_fit->dof},
                            {"describes_curve", ch.goodness_of_fit->describes_curve},
                            {"statistic", ch.goodness_of_fit->statistic},
                            {"value", Finite(ch.goodness_of_fit->value)}};
  } else {
    j["goodness_of_fit"] = nullptr;
  }
  return j;
}

}  // namespace mocapnoise::report
