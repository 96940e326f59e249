#include "mocapnoise/study.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include "mocapnoise/error.h"

namespace mocapnoise {

namespace {

// b(nu) = E[ln(chi2_nu / nu)].
double LogChiSquareBias(double nu) { return Digamma(nu / 2) - std::log(nu / 2); }

bool IsOctave(int64_t m) { return m > 0 && (m & (m - 1)) == 0; }

bool Testable(const DeviationPoint& p) {
  return p.terms > 0 && p.dev > 0 && std::isfinite(p.dev) && p.edf > 0 && std::isfinite(p.edf) &&
         IsOctave(p.m);
}

const StudyChannel* FindChannel(const StudyMember& m, const std::string& name) {
  for (const StudyChannel& c : m.channels) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

// The label value of every member as a number; throws InputError naming the member.
std::vector<double> NumericValues(const std::vector<StudyMember>& members, const std::string& by) {
  std::vector<double> values;
  for (const StudyMember& m : members) {
    const std::string& text = m.labels.at(by);
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(v)) {
      throw SpecError("member " + m.name + ": label " + by + "=" + Quoted(text) +
                      " is not a number, and --by " + by +
                      " orders numerically (--categorical orders by the text)");
    }
    values.push_back(v);
  }
  return values;
}

void CheckCompatible(const std::vector<StudyMember>& members,
                     const std::vector<std::string>& channels) {
  const StudyMember& first = members.front();
  for (const StudyMember& m : members) {
    if (std::abs(m.rate_hz - first.rate_hz) > 1e-9 * first.rate_hz) {
      throw SpecError("members have different sample rates: " + first.name + " " +
                      std::to_string(first.rate_hz) + " Hz, " + m.name + " " +
                      std::to_string(m.rate_hz) + " Hz");
    }
    for (const std::string& name : channels) {
      const StudyChannel* c = FindChannel(m, name);
      if (!c) {
        auto failed = m.failed_channels.find(name);
        throw SpecError("member " + m.name + " has no curve for channel " + name +
                        (failed != m.failed_channels.end() ? " (" + failed->second + ")"
                                                           : " (not in the recording)"));
      }
      const StudyChannel* c0 = FindChannel(first, name);
      if (c->unit != c0->unit) {
        throw SpecError("channel " + name + " is in " + Quoted(c0->unit) + " in " + first.name +
                        " but in " + Quoted(c->unit) + " in " + m.name);
      }
    }
  }
}

// Pairs of points of one step and channel that the test compares (same m).
struct Comparison {
  const DeviationPoint* from;
  const DeviationPoint* to;
};

std::vector<Comparison> Comparisons(const StudyChannel& a, const StudyChannel& b) {
  std::vector<Comparison> out;
  for (const DeviationPoint& p : a.curve) {
    if (!Testable(p)) continue;
    for (const DeviationPoint& q : b.curve) {
      if (q.m == p.m && Testable(q)) out.push_back({&p, &q});
    }
  }
  return out;
}

double StepZ(const Comparison& c, double min_ratio) {
  const double num = 2 * std::log(c.to->dev) - LogChiSquareBias(c.to->edf) -
                     2 * std::log(c.from->dev) + LogChiSquareBias(c.from->edf) -
                     2 * std::log(min_ratio);
  return num / std::sqrt(Trigamma(c.to->edf / 2) + Trigamma(c.from->edf / 2));
}

void RunMoreIsWorse(Study& s, const StudyOptions& o) {
  int64_t tests = 0;
  for (size_t k = 0; k + 1 < s.members.size(); ++k) {
    for (const std::string& ch : s.channels) {
      tests += static_cast<int64_t>(
          Comparisons(*FindChannel(s.members[k], ch), *FindChannel(s.members[k + 1], ch)).size());
    }
  }
  s.test.tests = tests;
  if (tests == 0) return;
  // Sidak: 1 - (1 - a)^(1/n), computed without cancellation.
  s.test.per_test_alpha = -std::expm1(std::log1p(-o.false_alarm) / static_cast<double>(tests));
  s.test.z_critical = NormalUpperQuantile(s.test.per_test_alpha);
  for (size_t k = 0; k + 1 < s.members.size(); ++k) {
    for (const std::string& ch : s.channels) {
      MoreIsWorse found;
      found.z = -HUGE_VAL;
      for (const Comparison& c :
           Comparisons(*FindChannel(s.members[k], ch), *FindChannel(s.members[k + 1], ch))) {
        const double z = StepZ(c, o.min_ratio);
        if (z <= s.test.z_critical) continue;
        found.taus_s.push_back(c.from->tau_s);
        if (z > found.z) {
          found.z = z;
          found.tau_s = c.from->tau_s;
          found.ratio = c.to->dev / c.from->dev;
        }
      }
      if (found.taus_s.empty()) continue;
      found.channel = ch;
      found.from = k;
      found.to = k + 1;
      s.anomalies.push_back(found);
    }
  }
}

}  // namespace

bool StudyOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (by.empty()) return fail("a study needs the label to order by (--by KEY)");
  if (!(false_alarm > 0 && false_alarm < 1)) return fail("the false-alarm rate must be in (0, 1)");
  if (!(min_ratio >= 1) || !std::isfinite(min_ratio)) return fail("the minimum ratio must be >= 1");
  return true;
}

Study BuildStudy(std::vector<StudyMember> members, const StudyOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw SpecError(error);
  if (members.size() < 2) throw SpecError("a study needs at least two members");
  std::set<std::string> names;
  for (const StudyMember& m : members) {
    if (!m.labels.count(o.by)) {
      std::string known;
      for (const auto& [k, v] : m.labels) known += (known.empty() ? "" : ", ") + k;
      throw SpecError("member " + m.name + " has no label " + Quoted(o.by) +
                      " (its labels: " + (known.empty() ? "none" : known) + ")");
    }
    if (!names.insert(m.name).second) throw SpecError("two members are named " + m.name);
  }
  Study s;
  s.order.resize(members.size());
  std::iota(s.order.begin(), s.order.end(), size_t{0});
  if (o.numeric) {
    const std::vector<double> v = NumericValues(members, o.by);
    std::stable_sort(s.order.begin(), s.order.end(),
                     [&](size_t a, size_t b) { return v[a] < v[b]; });
    for (size_t k = 0; k + 1 < s.order.size(); ++k) {
      if (v[s.order[k]] == v[s.order[k + 1]]) {
        throw SpecError("members " + members[s.order[k]].name + " and " +
                        members[s.order[k + 1]].name + " both have " + o.by + "=" +
                        members[s.order[k]].labels.at(o.by));
      }
    }
    for (size_t i : s.order) s.values.push_back(v[i]);
  } else {
    std::stable_sort(s.order.begin(), s.order.end(), [&](size_t a, size_t b) {
      return members[a].labels.at(o.by) < members[b].labels.at(o.by);
    });
  }
  for (size_t i : s.order) s.members.push_back(std::move(members[i]));
  if (o.channels.empty()) {
    for (const StudyChannel& c : s.members.front().channels) s.channels.push_back(c.name);
    for (const auto& [name, reason] : s.members.front().failed_channels) {
      throw SpecError("member " + s.members.front().name + " has no curve for channel " + name +
                      " (" + reason + "); leave it out with --channels");
    }
  } else {
    s.channels = o.channels;
  }
  if (s.channels.empty()) throw SpecError("the members have no channel to compare");
  CheckCompatible(s.members, s.channels);
  if (o.numeric) RunMoreIsWorse(s, o);
  return s;
}

StudyMember StudyMemberFromAnalysis(std::string name, std::map<std::string, std::string> labels,
                                    const AnalysisResult& r, Estimator estimator) {
  StudyMember m;
  m.name = std::move(name);
  m.labels = std::move(labels);
  m.rate_hz = r.rate_hz;
  for (const ChannelResult& c : r.channels) {
    const std::vector<DeviationPoint>* curve = nullptr;
    for (const auto& [e, points] : c.curves) {
      if (e == estimator) curve = &points;
    }
    if (!curve || curve->empty()) {
      m.failed_channels[c.name] =
          c.reason.empty() ? "no " + std::string(EstimatorName(estimator)) + " curve" : c.reason;
      continue;
    }
    StudyChannel sc{c.name, c.unit, *curve, std::nullopt};
    if (c.fit && c.fit->summary.usable()) sc.fit = c.fit->model;
    m.channels.push_back(std::move(sc));
  }
  return m;
}

double Digamma(double x) {
  double r = 0;
  while (x < 12) {
    r -= 1 / x;
    x += 1;
  }
  const double f = 1 / (x * x);
  return r + std::log(x) - 0.5 / x -
         f * (1.0 / 12 - f * (1.0 / 120 - f * (1.0 / 252 - f * (1.0 / 240 - f / 132))));
}

double Trigamma(double x) {
  double r = 0;
  while (x < 12) {
    r += 1 / (x * x);
    x += 1;
  }
  const double f = 1 / (x * x);
  return r + 1 / x + f / 2 +
         f / x * (1.0 / 6 - f * (1.0 / 30 - f * (1.0 / 42 - f * (1.0 / 30 - f * 5.0 / 66))));
}

double NormalUpperQuantile(double p) {
  // P(Z > z) = erfc(z / sqrt 2) / 2 falls in z: bisection to the last bit.
  double lo = -40, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 1e-13; ++i) {
    const double mid = (lo + hi) / 2;
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return (lo + hi) / 2;
}

}  // namespace mocapnoise
