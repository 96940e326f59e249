#include "mocapnoise/study.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <tuple>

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
    // strtod also reads hexadecimal ("0x10" = 16): a label is a decimal number or not one.
    if (text.empty() || *end != '\0' || !std::isfinite(v) ||
        text.find_first_of("xXpP") != std::string::npos) {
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
                                                           : " (not among its analysed channels)"));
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
  s.test.per_test_alpha = SidakPerTestAlpha(o.false_alarm, static_cast<double>(tests));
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

void Rank(Study& s) {
  const double tau0_s = 1 / s.members.front().rate_hz;
  for (const std::string& ch : s.channels) {
    for (const double nominal : {tau0_s, 1.0, 10.0}) {
      RankEntry best{ch, nominal, 0, 0, HUGE_VAL};
      for (size_t k = 0; k < s.members.size(); ++k) {
        const DeviationPoint* p = NearestPoint(FindChannel(s.members[k], ch)->curve, nominal);
        if (p && p->dev < best.dev) best.tau_s = p->tau_s, best.member = k, best.dev = p->dev;
      }
      if (std::isfinite(best.dev)) s.ranking.push_back(best);
    }
  }
}

// The point of `c` at factor m that the test can use, or null.
const DeviationPoint* TestablePoint(const StudyChannel& c, int64_t m) {
  for (const DeviationPoint& p : c.curve) {
    if (p.m == m && Testable(p)) return &p;
  }
  return nullptr;
}

void FindExtremes(Study& s, const StudyOptions& o) {
  struct Triple {
    size_t k;
    const std::string* ch;
    const DeviationPoint *prev, *mid, *next;
  };
  std::vector<Triple> triples;
  for (size_t k = 1; k + 1 < s.members.size(); ++k) {
    for (const std::string& ch : s.channels) {
      for (const DeviationPoint& p : FindChannel(s.members[k], ch)->curve) {
        if (!Testable(p)) continue;
        const DeviationPoint* a = TestablePoint(*FindChannel(s.members[k - 1], ch), p.m);
        const DeviationPoint* b = TestablePoint(*FindChannel(s.members[k + 1], ch), p.m);
        if (a && b) triples.push_back({k, &ch, a, &p, b});
      }
    }
  }
  s.extremes_test.tests = 2 * static_cast<int64_t>(triples.size());  // both directions
  if (triples.empty()) return;
  s.extremes_test.per_test_alpha =
      SidakPerTestAlpha(o.false_alarm, static_cast<double>(s.extremes_test.tests));
  s.extremes_test.z_critical = NormalUpperQuantile(s.extremes_test.per_test_alpha);
  // The tau of the largest z, per (member, channel, drop or outlier).
  std::map<std::tuple<size_t, std::string, bool>, Extremum> found;
  for (const Triple& t : triples) {
    for (const Extremum::Kind kind : {Extremum::Kind::kDrop, Extremum::Kind::kOutlier}) {
      const bool drop = kind == Extremum::Kind::kDrop;
      // A drop: from the member up to each neighbour the deviation grew; an outlier: from each
      // neighbour up to the member.
      const double z = std::min(
          drop ? StepZ({t.mid, t.prev}, o.min_ratio) : StepZ({t.prev, t.mid}, o.min_ratio),
          drop ? StepZ({t.mid, t.next}, o.min_ratio) : StepZ({t.next, t.mid}, o.min_ratio));
      if (z <= s.extremes_test.z_critical) continue;
      auto [it, fresh] = found.try_emplace({t.k, *t.ch, drop});
      if (fresh || z > it->second.z) {
        it->second = {
            kind, *t.ch, t.k, t.mid->tau_s, t.mid->dev / t.prev->dev, t.mid->dev / t.next->dev, z};
      }
    }
  }
  for (auto& [key, e] : found) s.extremes.push_back(e);
}

}  // namespace

const DeviationPoint* NearestPoint(const std::vector<DeviationPoint>& curve, double tau_s) {
  const DeviationPoint* best = nullptr;
  double dist = 0.5 * std::log(2.0);
  for (const DeviationPoint& p : curve) {
    const double d = std::abs(std::log(p.tau_s / tau_s));
    if (p.dev > 0 && std::isfinite(p.dev) && d <= dist) best = &p, dist = d;
  }
  return best;
}

double SidakPerTestAlpha(double family_alpha, double tests) {
  return -std::expm1(std::log1p(-family_alpha) / tests);
}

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
      const bool estimator_missing = reason.rfind("no ", 0) == 0 && reason.ends_with(" curve");
      throw SpecError("member " + s.members.front().name + " has no curve for channel " + name +
                      " (" + reason + "); " +
                      (estimator_missing ? "compare an --estimator the members computed"
                                         : "leave it out with --channels"));
    }
  } else {
    s.channels = o.channels;
  }
  if (s.channels.empty()) throw SpecError("the members have no channel to compare");
  CheckCompatible(s.members, s.channels);
  Rank(s);
  if (o.numeric) {
    RunMoreIsWorse(s, o);
    FindExtremes(s, o);
  }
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
