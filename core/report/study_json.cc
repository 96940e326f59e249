#include "mocapnoise/report/study_json.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/model_json.h"

namespace mocapnoise::report {

using nlohmann::json;

namespace {

double NumberOr(const json& j, const char* key, double fallback) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

DeviationPoint PointFromJson(const json& p) {
  DeviationPoint d;
  d.m = p.value("m", int64_t{0});
  d.tau_s = NumberOr(p, "tau_s", 0);
  d.dev = NumberOr(p, "dev", 0);
  d.terms = p.value("terms", int64_t{0});
  d.edf = NumberOr(p, "edf", 0);  // null: no EDF
  d.alpha = p.value("alpha", 0);
  d.alpha_identified = p.value("alpha_identified", false);
  d.lo = NumberOr(p, "lo", 0);
  d.hi = NumberOr(p, "hi", 0);
  d.bias_corrected = p.value("bias_corrected", false);
  return d;
}

const json& ChannelOf(const json& analysis, const std::string& name) {
  for (const json& c : analysis["channels"]) {
    if (c.value("name", "") == name) return c;
  }
  throw std::logic_error("study channel " + name + " is not in its member's analysis");
}

// The fit's coefficient `key` of every member (null without a fit) and its 95 % interval.
json Series(const std::vector<const json*>& fits, const char* key) {
  json value = json::array(), ci = json::array();
  for (const json* f : fits) {
    if (!f) {
      value.push_back(nullptr);
      ci.push_back(nullptr);
      continue;
    }
    value.push_back((*f)[key]);
    const json& c = (*f)["ci95"];
    ci.push_back(c.is_object() && c.contains(key) ? c[key] : json(nullptr));
  }
  return {{"value", value}, {"ci95", ci}};
}

// The members' Gauss-Markov terms matched across the label order into tracks by T_c (the paper
// compares a term across camera counts, Figs. 14-16): a term joins the track whose last T_c is
// nearest in log T_c within a factor 3, each track taking at most one term a member; any other
// term starts a track. Each track lists q_c and T_c a member (null where it has none).
json GaussMarkovTracks(const std::vector<const json*>& fits) {
  struct Track {
    double last_log_tc;
    size_t last_member;
    json qc, tc;
  };
  std::vector<Track> tracks;
  const size_t n = fits.size();
  for (size_t k = 0; k < n; ++k) {
    if (!fits[k] || !(*fits[k]).contains("gauss_markov")) continue;
    for (const json& g : (*fits[k])["gauss_markov"]) {
      const double tc = NumberOr(g, "tc_s", 0), qc = NumberOr(g, "qc", 0);
      if (!(tc > 0) || !(qc > 0)) continue;
      Track* best = nullptr;
      double dist = std::log(3.0);
      for (Track& t : tracks) {
        const double d = std::abs(std::log(tc) - t.last_log_tc);
        if (t.last_member != k && d <= dist) best = &t, dist = d;
      }
      if (!best) {
        tracks.push_back(
            {0, n, json(std::vector<std::nullptr_t>(n)), json(std::vector<std::nullptr_t>(n))});
        best = &tracks.back();
      }
      best->last_log_tc = std::log(tc);
      best->last_member = k;
      best->qc[k] = qc;
      best->tc[k] = tc;
    }
  }
  json out = json::array();
  for (const Track& t : tracks) out.push_back({{"qc", t.qc}, {"tc_s", t.tc}});
  return out;
}

json Coefficients(const std::vector<const json*>& fits) {
  json j = json::object();
  for (const char* key : {"h_m2", "h_m1", "h_0", "h_1", "h_2", "drift"}) j[key] = Series(fits, key);
  // The Gauss-Markov and sinusoid terms of each member as fitted (ordered by T_c, f0).
  json gm = json::array(), sn = json::array(), units = nullptr;
  for (const json* f : fits) {
    gm.push_back(f ? (*f)["gauss_markov"] : json(nullptr));
    sn.push_back(f ? (*f)["sinusoids"] : json(nullptr));
    if (f && units.is_null() && f->contains("units")) units = (*f)["units"];
  }
  j["gauss_markov"] = gm;
  j["gauss_markov_tracks"] = GaussMarkovTracks(fits);
  j["sinusoids"] = sn;
  j["units"] = units;
  return j;
}

// Table-1 statistics of the first two markers a member (mocapnoise.analysis/1 "pair"), one
// series a statistic in the study's order, null where a member has no pair.
json PairSeries(const Study& s, const std::vector<json>& analyses) {
  static const char* kKeys[] = {"sigma1", "sigma2",   "cov12",    "rho12",   "mu_L",   "sigma_L",
                                "mu_e",   "sigma_A1", "sigma_A2", "sigma_B", "sigma_C"};
  json out = json::object();
  bool any = false;
  for (const char* key : kKeys) out[key] = json::array();
  out["markers"] = json::array();
  for (size_t k = 0; k < s.members.size(); ++k) {
    const json& a = analyses[s.order[k]];
    const bool has = a.contains("pair") && a["pair"].is_object();
    any = any || has;
    out["markers"].push_back(has ? a["pair"]["markers"] : json(nullptr));
    for (const char* key : kKeys) out[key].push_back(has ? a["pair"][key] : json(nullptr));
  }
  return any ? out : json(nullptr);
}

json ChannelJson(const Study& s, const std::string& estimator, const std::string& name,
                 const std::vector<json>& analyses) {
  json curves = json::array();
  std::vector<const json*> fits;
  std::string unit;
  for (size_t k = 0; k < s.members.size(); ++k) {
    const json& ch = ChannelOf(analyses[s.order[k]], name);
    unit = ch.value("unit", "");
    curves.push_back({{"member", s.members[k].name}, {"points", ch["curves"][estimator]}});
    const bool fitted = ch.contains("fit") && ch["fit"].is_object();
    fits.push_back(fitted ? &ch["fit"] : nullptr);
  }
  return {{"name", name},
          {"unit", unit},
          {"estimator", estimator},
          {"curves", curves},
          {"coefficients", Coefficients(fits)}};
}

}  // namespace

StudyMember StudyMemberFromJson(std::string name, std::map<std::string, std::string> labels,
                                const json& a, Estimator estimator) {
  if (!a.is_object() || a.value("schema", "") != "mocapnoise.analysis/1" ||
      !a.contains("channels")) {
    throw SpecError(name + ": not an analysis document (schema mocapnoise.analysis/1)");
  }
  StudyMember m;
  m.name = std::move(name);
  m.labels = std::move(labels);
  m.rate_hz = NumberOr(a["input"], "rate_hz", 0);
  const std::string e(EstimatorName(estimator));
  for (const json& c : a["channels"]) {
    const std::string ch = c.value("name", "");
    const json* curve = c.contains("curves") && c["curves"].contains(e) ? &c["curves"][e] : nullptr;
    if (!curve || curve->empty()) {
      m.failed_channels[ch] = c.contains("reason") && c["reason"].is_string()
                                  ? c["reason"].get<std::string>()
                                  : "no " + e + " curve";
      continue;
    }
    StudyChannel sc{ch, c.value("unit", ""), {}, std::nullopt};
    for (const json& p : *curve) sc.curve.push_back(PointFromJson(p));
    if (c.contains("fit") && c["fit"].is_object()) sc.fit = ModelFromJson(c["fit"]);
    m.channels.push_back(std::move(sc));
  }
  return m;
}

json StudyToJson(const Study& s, const StudyOptions& o, const std::vector<json>& analyses) {
  json j;
  j["schema"] = "mocapnoise.study/1";
  j["by"] = o.by;
  j["order"] = o.numeric ? "numeric" : "categorical";
  json members = json::array();
  for (size_t k = 0; k < s.members.size(); ++k) {
    const StudyMember& m = s.members[k];
    members.push_back({{"name", m.name},
                       {"labels", m.labels},
                       {"value", o.numeric ? json(s.values[k]) : json(m.labels.at(o.by))},
                       {"rate_hz", m.rate_hz}});
  }
  j["members"] = members;
  const std::string e(EstimatorName(o.estimator));
  json channels = json::array();
  for (const std::string& name : s.channels) channels.push_back(ChannelJson(s, e, name, analyses));
  j["channels"] = channels;
  j["pair"] = PairSeries(s, analyses);
  json anomalies = json::array();
  for (const MoreIsWorse& a : s.anomalies) {
    anomalies.push_back({{"kind", "more_is_worse"},
                         {"channel", a.channel},
                         {"tau_s", a.tau_s},
                         {"from", s.members[a.from].name},
                         {"to", s.members[a.to].name},
                         {"from_value", s.values[a.from]},
                         {"to_value", s.values[a.to]},
                         {"ratio", a.ratio},
                         {"z", a.z},
                         {"taus_s", a.taus_s}});
  }
  j["anomalies"] = anomalies;
  j["test"] = {{"kind", "more_is_worse"},
               {"statistic", "log chi-square difference, EDF of the curves"},
               {"min_ratio", o.min_ratio},
               {"false_alarm", o.false_alarm},
               {"correction", "sidak"},
               {"tests", s.test.tests},
               {"per_test_alpha", s.test.per_test_alpha},
               {"z_critical", s.test.z_critical}};
  if (!o.numeric) j["test"]["skipped"] = "the order is categorical";
  json ranking = json::array();
  for (const RankEntry& r : s.ranking) {
    ranking.push_back({{"channel", r.channel},
                       {"nominal_tau_s", r.nominal_tau_s},
                       {"tau_s", r.tau_s},
                       {"best", s.members[r.member].name},
                       {"dev", r.dev}});
  }
  j["ranking"] = ranking;
  json drops = json::array(), outliers = json::array();
  for (const Extremum& e : s.extremes) {
    const bool drop = e.kind == Extremum::Kind::kDrop;
    (drop ? drops : outliers)
        .push_back({{"kind", drop ? "drop" : "outlier"},
                    {"channel", e.channel},
                    {"member", s.members[e.member].name},
                    {"value", s.values[e.member]},
                    {"tau_s", e.tau_s},
                    {"ratio_prev", e.ratio_prev},
                    {"ratio_next", e.ratio_next},
                    {"z", e.z}});
  }
  j["drops"] = drops;
  j["outliers"] = outliers;
  j["extremes_test"] = {{"kind", "both_neighbours"},
                        {"tests", s.extremes_test.tests},
                        {"per_test_alpha", s.extremes_test.per_test_alpha},
                        {"z_critical", s.extremes_test.z_critical}};
  return j;
}

namespace {

std::string ThreeDigits(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v;
  return s.str();
}

}  // namespace

std::vector<std::string> StudyNotes(const std::vector<std::string>& names,
                                    const std::vector<json>& analyses, const json& study) {
  std::vector<std::string> notes;
  double shortest_s = HUGE_VAL, longest_s = 0;
  for (size_t k = 0; k < analyses.size(); ++k) {
    for (const json& w : analyses[k].value("warnings", json::array())) {
      notes.push_back(Escaped(names[k]) + ": warning: " + Escaped(w.get<std::string>()));
    }
    if (analyses[k].contains("static_check") &&
        analyses[k]["static_check"].value("verdict", "") == "not_static") {
      notes.push_back(Escaped(names[k]) + " is not static (motion, not noise)");
    }
    const json& in = analyses[k]["input"];
    const double length_s = in.value("frames", 0.0) / in.value("rate_hz", 1.0);
    shortest_s = std::min(shortest_s, length_s);
    longest_s = std::max(longest_s, length_s);
  }
  if (longest_s > 1.5 * shortest_s) {
    notes.push_back("note: the members are " + ThreeDigits(shortest_s) + " to " +
                    ThreeDigits(longest_s) +
                    " s long; a step is tested only at the tau both of its members reach");
  }
  for (const json& ch : study["channels"]) {
    for (const json& c : ch["curves"]) {
      bool moves = false;
      for (const json& p : c["points"]) moves = moves || NumberOr(p, "dev", 0) > 0;
      if (!moves) {
        notes.push_back("warning: " + Escaped(c["member"].get<std::string>()) + ": channel " +
                        Escaped(ch["name"].get<std::string>()) +
                        " has no non-zero deviation (a frozen or empty channel?); the steps to "
                        "and from it are not tested");
      }
    }
  }
  return notes;
}

}  // namespace mocapnoise::report
