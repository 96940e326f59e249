#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "mocapnoise/error.h"
#include "mocapnoise/monitor.h"

namespace mocapnoise {

namespace {

// Regularised incomplete beta I_x(a, b) by its continued fraction, evaluated with the modified
// Lentz method (Press et al., Numerical Recipes 3rd ed. §6.4).
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 500; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    if (std::abs(d) < kTiny) d = kTiny;
    c = 1 + aa / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1 / d;
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1) < kEps) break;
  }
  return h;
}

double RegularizedBeta(double x, double a, double b) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * BetaContinuedFraction(a, b, x) / a;
  return 1 - front * BetaContinuedFraction(b, a, 1 - x) / b;
}

// One-sided critical value of the largest of k statistics at family-wise level alpha (Sidak).
double SidakCritical(double alpha, size_t k, double dof) {
  return StudentTUpperQuantile(
      SidakPerTestAlpha(alpha, static_cast<double>(std::max<size_t>(k, 1))), dof);
}

}  // namespace

double StudentTUpperTail(double t, double dof) {
  // P(T > t) = I_{dof/(dof+t^2)}(dof/2, 1/2) / 2 for t >= 0 (Abramowitz & Stegun 26.7.1).
  const double tail = 0.5 * RegularizedBeta(dof / (dof + t * t), dof / 2, 0.5);
  return t >= 0 ? tail : 1 - tail;
}

double StudentTUpperQuantile(double p, double dof) {
  if (!(p > 0 && p < 1) || !(dof > 0)) throw SpecError("t quantile needs 0 < p < 1 and dof > 0");
  if (p > 0.5) return -StudentTUpperQuantile(1 - p, dof);
  double lo = 0, hi = 1;
  while (StudentTUpperTail(hi, dof) > p) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StudentTUpperTail(mid, dof) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

bool CheckOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error) *error = what;
    return false;
  };
  if (min_members < 3) return fail("a baseline needs at least 3 members (min_members >= 3)");
  if (!(lambda > 0 && lambda <= 1)) return fail("the EWMA weight lambda must be in (0, 1]");
  if (!(alert_alpha > 0 && alert_alpha < warn_alpha && warn_alpha < 0.5)) {
    return fail("need 0 < alert_alpha < warn_alpha < 0.5");
  }
  return true;
}

const char* VerdictName(Verdict v) {
  switch (v) {
    case Verdict::kOk:
      return "ok";
    case Verdict::kWarn:
      return "warn";
    case Verdict::kAlert:
      return "alert";
  }
  return "ok";
}

Baseline BuildBaseline(const std::vector<Fingerprint>& members, const CheckOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError(error);
  if (static_cast<int>(members.size()) < options.min_members) {
    throw SpecError("a baseline needs " + std::to_string(options.min_members) +
                    " sessions or more to measure the spread between sessions, got " +
                    std::to_string(members.size()));
  }
  std::map<std::string, std::vector<const FingerprintValue*>> by_key;
  for (const Fingerprint& f : members) {
    for (const FingerprintValue& v : f.values) by_key[v.key].push_back(&v);
  }
  Baseline b;
  b.members = static_cast<int>(members.size());
  for (const auto& [key, vs] : by_key) {
    if (vs.size() != members.size()) continue;  // a value every member has
    double mean = 0, within = 0;
    for (const FingerprintValue* v : vs)
      mean += std::log(v->value), within += v->log_se * v->log_se;
    mean /= static_cast<double>(vs.size());
    within /= static_cast<double>(vs.size());
    double var = 0;
    for (const FingerprintValue* v : vs) var += std::pow(std::log(v->value) - mean, 2);
    var /= static_cast<double>(vs.size() - 1);
    b.values.push_back({key, mean, std::sqrt(std::max(var, within)), b.members, std::sqrt(within)});
  }
  if (b.values.empty())
    throw SpecError("the baseline's sessions have no fingerprint value in common");
  return b;
}

namespace {

// "1.2235" -> "1.22": the reason's numbers at the precision they mean.
std::string Fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// How far a value is over the critical value of its verdict: an alert is decided by the
// larger of t and EWMA t, a warning also by a session t far below the baseline (|t|).
double Excess(const CheckedValue& v) { return std::max({v.t, v.ewma_t, -v.t}); }

// The verdicts of one session's values against the critical values of its value count.
RoomCheck Judge(std::vector<CheckedValue> values, const CheckOptions& options, double dof,
                bool repeat) {
  RoomCheck out;
  out.repeat = repeat;
  out.values = std::move(values);
  out.alert_t = SidakCritical(options.alert_alpha, out.values.size(), dof);
  out.warn_t = SidakCritical(options.warn_alpha, out.values.size(), dof);
  const CheckedValue* decisive = nullptr;
  for (CheckedValue& v : out.values) {
    const double up = std::max(v.t, v.ewma_t);
    v.verdict = up > out.alert_t                       ? Verdict::kAlert
                : up > out.warn_t || v.t < -out.warn_t ? Verdict::kWarn
                                                       : Verdict::kOk;
    if (v.verdict == Verdict::kOk) continue;
    // One critical value per verdict, so the largest statistic is the furthest over it.
    const auto score = [](const CheckedValue& c) {
      return c.verdict == Verdict::kAlert ? std::max(c.t, c.ewma_t) : Excess(c);
    };
    if (!decisive || v.verdict > decisive->verdict ||
        (v.verdict == decisive->verdict && score(v) > score(*decisive))) {
      decisive = &v;
    }
  }
  out.verdict = decisive ? decisive->verdict : Verdict::kOk;
  if (decisive) {
    const CheckedValue& d = *decisive;
    const bool alert = d.verdict == Verdict::kAlert;
    const bool low = !alert && -d.t >= std::max(d.t, d.ewma_t);
    const bool by_ewma = !low && d.ewma_t > d.t;
    // A repeat moves no chart: its EWMA t is the chart's state (0 after a restart), not this
    // session's, so the reason names the chart as unchanged instead of quoting it.
    const std::string ewma =
        !repeat   ? "EWMA t " + Fixed(d.ewma_t, 1)
        : by_ewma ? "the chart stands at EWMA t " + Fixed(d.ewma_t, 1) + ", unchanged by a repeat"
                  : "repeat: chart unchanged";
    out.reason = d.key + (low ? " is lower than the baseline: x" : " grew: x") +
                 Fixed(d.ratio, d.ratio < 10 ? 2 : 1) + " of the baseline (" +
                 (by_ewma ? ewma + ", session t " + Fixed(d.t, 1)
                          : "session t " + Fixed(d.t, 1) + ", " + ewma) +
                 (alert ? ", alert above " + Fixed(out.alert_t, 1)
                        : ", warning beyond " + Fixed(out.warn_t, 1)) +
                 ")";
  }
  return out;
}

// The session's deviation from a baseline value: r (unit variance in control, the EWMA's input)
// and t (Student t), with the session's own estimation error beyond the members' (the
// header's q) added to the between-session spread.
struct Deviation {
  double r = 0, t = 0;
};
Deviation DeviationOf(const BaselineValue& b, const FingerprintValue& v, double n) {
  const double d = std::log(v.value) - b.mean_log;
  const double extra =
      b.within_log_se > 0 ? v.log_se * v.log_se - b.within_log_se * b.within_log_se : 0;
  const double q = std::max(0.0, extra) / (b.sd_log * b.sd_log);
  return {d / (b.sd_log * std::sqrt(1 + q)), d / (b.sd_log * std::sqrt(1 + q + 1 / n))};
}

// In-control variance of the EWMA after j sessions (the header's V_j).
double EwmaVariance(double lambda, double n, int j) {
  const double decay = std::pow(1 - lambda, j);
  return lambda / (2 - lambda) * (1 - decay * decay) + (1 - decay) * (1 - decay) / n;
}

// The baseline's geometric mean and the band exp(m_k -/+ alert_t s_k sqrt(1 + 1/n)) of each
// checked value: t > alert_t <=> value > band_high.
void SetBands(const Baseline& baseline, RoomCheck* out) {
  const double n = baseline.members;
  for (CheckedValue& v : out->values) {
    const auto b = std::find_if(baseline.values.begin(), baseline.values.end(),
                                [&](const BaselineValue& x) { return x.key == v.key; });
    if (b == baseline.values.end()) continue;
    const double sd_t = b->sd_log * std::sqrt(1 + 1 / n);
    v.baseline_geomean = std::exp(b->mean_log);
    v.band_low = v.baseline_geomean * std::exp(-out->alert_t * sd_t);
    v.band_high = v.baseline_geomean * std::exp(out->alert_t * sd_t);
  }
}

}  // namespace

bool HasBaselineValue(const Baseline& baseline, const Fingerprint& session) {
  return std::any_of(baseline.values.begin(), baseline.values.end(), [&](const BaselineValue& b) {
    return std::any_of(session.values.begin(), session.values.end(),
                       [&](const FingerprintValue& v) { return v.key == b.key; });
  });
}

RoomCheck CheckNextSession(const Baseline& baseline, const Fingerprint& session,
                           const std::vector<EwmaChart>& charts, const CheckOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError(error);
  const double n = baseline.members, dof = n - 1, lambda = options.lambda;
  std::vector<EwmaChart> next;
  std::vector<CheckedValue> values;
  for (const BaselineValue& b : baseline.values) {
    EwmaChart c{b.key, 0, 0};
    const auto was = std::find_if(charts.begin(), charts.end(),
                                  [&](const EwmaChart& e) { return e.key == b.key; });
    if (was != charts.end()) c = *was;
    const auto it = std::find_if(session.values.begin(), session.values.end(),
                                 [&](const FingerprintValue& v) { return v.key == b.key; });
    if (it != session.values.end()) {  // a value the session lacks keeps its chart
      const Deviation dev = DeviationOf(b, *it, n);
      c.ewma = lambda * dev.r + (1 - lambda) * c.ewma;
      ++c.sessions;
      values.push_back({b.key, it->value, std::exp(std::log(it->value) - b.mean_log), dev.t,
                        c.ewma / std::sqrt(EwmaVariance(lambda, n, c.sessions)), Verdict::kOk,
                        it->tau_s});
    }
    next.push_back(std::move(c));
  }
  if (values.empty()) throw SpecError("the session has none of the baseline's values");
  RoomCheck out = Judge(std::move(values), options, dof, false);
  SetBands(baseline, &out);
  // Control-chart practice: an alert is the signal, so the chart restarts after it and runs
  // over the sessions since the last alert (a room that was fixed is ok at once).
  if (out.verdict == Verdict::kAlert) {
    for (EwmaChart& c : next) c.ewma = 0, c.sessions = 0;
  }
  out.charts = std::move(next);
  return out;
}

std::vector<EwmaChart> ChartsBefore(const Baseline& baseline, std::vector<ChartedSession> sessions,
                                    int64_t job_id, const CheckOptions& options) {
  std::erase_if(sessions, [&](const ChartedSession& s) { return s.job_id >= job_id; });
  std::stable_sort(
      sessions.begin(), sessions.end(),
      [](const ChartedSession& a, const ChartedSession& b) { return a.job_id < b.job_id; });
  std::vector<EwmaChart> charts;
  for (const ChartedSession& s : sessions) {
    if (!HasBaselineValue(baseline, s.fingerprint)) continue;  // checked nothing, moved nothing
    charts = CheckNextSession(baseline, s.fingerprint, charts, options).charts;
  }
  return charts;
}

RoomCheck CheckSession(const Baseline& baseline, const std::vector<Fingerprint>& sessions,
                       const CheckOptions& options) {
  if (sessions.empty()) throw SpecError("no session to check");
  std::vector<EwmaChart> charts;
  for (size_t s = 0; s + 1 < sessions.size(); ++s) {
    if (!HasBaselineValue(baseline, sessions[s])) continue;  // checked nothing, moved nothing
    charts = CheckNextSession(baseline, sessions[s], charts, options).charts;
  }
  return CheckNextSession(baseline, sessions.back(), charts, options);
}

RoomCheck CheckRepeat(const Baseline& baseline, const Fingerprint& repeat,
                      const std::vector<EwmaChart>& charts, const CheckOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw SpecError(error);
  const double n = baseline.members;
  std::vector<CheckedValue> values;
  for (const BaselineValue& b : baseline.values) {
    for (const FingerprintValue& v : repeat.values) {
      if (v.key != b.key) continue;
      // The EWMA t as the counted sessions left it (0 for a chart not started or restarted).
      const auto c = std::find_if(charts.begin(), charts.end(),
                                  [&](const EwmaChart& e) { return e.key == b.key; });
      const double ewma_t = c == charts.end() || c->sessions <= 0
                                ? 0
                                : c->ewma / std::sqrt(EwmaVariance(options.lambda, n, c->sessions));
      values.push_back({b.key, v.value, std::exp(std::log(v.value) - b.mean_log),
                        DeviationOf(b, v, n).t, ewma_t, Verdict::kOk, v.tau_s});
    }
  }
  if (values.empty()) throw SpecError("the session has none of the baseline's values");
  RoomCheck out = Judge(std::move(values), options, n - 1, true);
  SetBands(baseline, &out);
  out.charts = charts;  // a repeat is no new session: the charts stay as they were
  return out;
}

RoomCheck CheckRepeat(const Baseline& baseline, const std::vector<Fingerprint>& sessions,
                      const Fingerprint& repeat, const CheckOptions& options) {
  std::vector<EwmaChart> charts;
  if (!sessions.empty()) charts = CheckSession(baseline, sessions, options).charts;
  return CheckRepeat(baseline, repeat, charts, options);
}

}  // namespace mocapnoise
