// Structure-averaged intervals (model_average.h): Akaike weights over the sane structures and
// the unconditional standard error of Buckland et al. (1997).

#include "fit/model_average.h"

#include <cmath>
#include <vector>

#include "fit/asymptotic.h"

namespace mocapnoise::fit_internal {

namespace {

// Two-sided 95 % normal quantile.
constexpr double kZ95 = 1.959963984540054;
// A GM term (sinusoid) of another structure is the same term when its T_c (f0) is within this
// factor of the chosen one; otherwise that structure has no counterpart for it.
constexpr double kMatchRatio = 10.0;
// Structures whose normalised Akaike weight is below this are left out (score more than ~9
// above the best): they cannot move an interval visibly.
constexpr double kMinWeight = 1e-3;

// One parameter of one structure: its estimate and interval.
struct Estimate {
  double value = 0;
  Interval ci;
};

// Log-space standard error of a log-symmetric interval around value.
double SigmaLog(const Estimate& e) {
  return e.value > 0 && e.ci.hi > e.value ? std::log(e.ci.hi / e.value) / kZ95 : 0;
}

// Index of the term in `values` nearest to `target` in log, within kMatchRatio; -1 if none.
int Nearest(const std::vector<double>& values, double target) {
  int best = -1;
  double d_best = std::log(kMatchRatio);
  for (size_t k = 0; k < values.size(); ++k) {
    const double d = std::abs(std::log(values[k] / target));
    if (d <= d_best) {
      d_best = d;
      best = int(k);
    }
  }
  return best;
}

// The parameters of a fit with intervals, flattened: the five power laws, then (q_c, T_c) per
// GM term, then (A, f0) per sinusoid; each GM/sinusoid pair keyed by T_c / f0 for matching.
struct Flat {
  std::vector<Estimate> power;                              // h_m2 .. h_2
  std::vector<std::pair<Estimate, Estimate>> gm, sinusoid;  // (q_c, T_c), (A, f0)
  std::vector<double> tc_s, f0_hz;
};

Flat Flatten(const NoiseModel& m, const FitResult& r) {
  Flat f;
  const double h[] = {m.h_m2, m.h_m1, m.h_0, m.h_1, m.h_2};
  const Interval ci[] = {r.ci_h_m2, r.ci_h_m1, r.ci_h_0, r.ci_h_1, r.ci_h_2};
  for (size_t j = 0; j < 5; ++j) f.power.push_back({h[j], ci[j]});
  for (size_t k = 0; k < m.gauss_markov.size() && k < r.ci_gauss_markov.size(); ++k) {
    const GaussMarkovTerm& g = m.gauss_markov[k];
    f.gm.push_back({{g.qc, r.ci_gauss_markov[k].first}, {g.tc_s, r.ci_gauss_markov[k].second}});
    f.tc_s.push_back(g.tc_s);
  }
  for (size_t k = 0; k < m.sinusoids.size() && k < r.ci_sinusoids.size(); ++k) {
    const SinusoidTerm& s = m.sinusoids[k];
    f.sinusoid.push_back(
        {{s.amplitude, r.ci_sinusoids[k].first}, {s.f0_hz, r.ci_sinusoids[k].second}});
    f.f0_hz.push_back(s.f0_hz);
  }
  return f;
}

// A GM term or sinusoid of another structure must be plainly in the record (FitResult's
// detectability >= 5) for that structure to widen the chosen one's intervals.
constexpr double kRivalDetectability = 5.0;

// Whether `f` has a GM term or sinusoid below kRivalDetectability. Such a structure is a nested
// one plus a term the record barely shows: the nested structure, also among the sane ones,
// already carries its explanation of the curve, and the weak term's optimum is so loosely
// determined that round-off in the data moves it, and with it the other parameters' estimates
// in that structure (a rotated copy of a rigid body's frames widened intervals differently).
bool HasWeakTerm(Problem& P, const StructureFit& f, bool drift) {
  const std::vector<double> d = Detectabilities(P, f, drift);
  for (size_t k = size_t(kPowerLaws) + 1; k < d.size(); ++k) {
    if (!(d[k] >= kRivalDetectability)) return true;
  }
  return false;
}

// Accumulates, for one parameter of the chosen fit, the weighted unconditional SE.
class Widener {
 public:
  explicit Widener(const Estimate& chosen, double w_best)
      : chosen_(chosen), sum_w_(w_best), sum_ws_(w_best * SigmaLog(chosen)) {}
  void Add(const Estimate& other, double w) {
    if (!(other.value > 0) || !(chosen_.value > 0)) {
      if (!(chosen_.value > 0) && other.ci.hi > 0) {  // zero in the chosen fit
        sum_w_ += w;
        sum_hi_ += w * other.ci.hi;
      }
      return;
    }
    const double dev = std::log(other.value / chosen_.value);
    sum_w_ += w;
    sum_ws_ += w * std::sqrt(SigmaLog(other) * SigmaLog(other) + dev * dev);
  }
  Interval Result(double w_best) const {
    Interval ci = chosen_.ci;
    if (!(chosen_.value > 0)) {
      const double hi = (w_best * ci.hi + sum_hi_) / sum_w_;
      if (hi > ci.hi) ci.hi = hi;
      return ci;
    }
    const double s = sum_ws_ / sum_w_;
    const Interval wide{chosen_.value * std::exp(-kZ95 * s), chosen_.value * std::exp(kZ95 * s)};
    if (wide.lo < ci.lo) ci.lo = wide.lo;
    if (wide.hi > ci.hi) ci.hi = wide.hi;
    return ci;
  }

 private:
  Estimate chosen_;
  double sum_w_, sum_ws_, sum_hi_ = 0;
};

}  // namespace

void AddStructureUncertainty(Problem& P, const StructureFit& best,
                             const std::vector<std::pair<double, StructureFit>>& sane, bool drift,
                             FitResult* result) {
  if (!result->has_ci) return;
  double best_score = HUGE_VAL;
  for (const auto& [score, f] : sane) {
    if (f.structure.gm == best.structure.gm && f.structure.sin == best.structure.sin)
      best_score = score;
  }
  if (!std::isfinite(best_score)) return;
  double total = 0;
  for (const auto& [score, f] : sane) total += std::exp(-(score - best_score) / 2);
  const double w_best = 1 / total;
  const Flat chosen = Flatten(result->model, *result);
  std::vector<Widener> power, gm_q, gm_t, sin_a, sin_f;
  for (const Estimate& e : chosen.power) power.emplace_back(e, w_best);
  for (const auto& [q, t] : chosen.gm) {
    gm_q.emplace_back(q, w_best);
    gm_t.emplace_back(t, w_best);
  }
  for (const auto& [a, f0] : chosen.sinusoid) {
    sin_a.emplace_back(a, w_best);
    sin_f.emplace_back(f0, w_best);
  }
  bool any = false;
  for (const auto& [score, f] : sane) {
    if (f.structure.gm == best.structure.gm && f.structure.sin == best.structure.sin) continue;
    const double w = std::exp(-(score - best_score) / 2) / total;
    if (w < kMinWeight) continue;
    P.excluded() = f.excluded;
    if (HasWeakTerm(P, f, drift)) continue;
    FitResult alt;
    alt.model = ToModel(f, drift);
    alt.gm = f.structure.gm;
    alt.sin = f.structure.sin;
    AddAsymptoticIntervals(P, f, drift, &alt);
    if (!alt.has_ci) continue;
    any = true;
    const Flat other = Flatten(alt.model, alt);
    for (size_t j = 0; j < power.size(); ++j) power[j].Add(other.power[j], w);
    for (size_t k = 0; k < chosen.gm.size(); ++k) {
      const int m = Nearest(other.tc_s, chosen.tc_s[k]);
      if (m < 0) continue;
      gm_q[k].Add(other.gm[size_t(m)].first, w);
      gm_t[k].Add(other.gm[size_t(m)].second, w);
    }
    for (size_t k = 0; k < chosen.sinusoid.size(); ++k) {
      const int m = Nearest(other.f0_hz, chosen.f0_hz[k]);
      if (m < 0) continue;
      sin_a[k].Add(other.sinusoid[size_t(m)].first, w);
      sin_f[k].Add(other.sinusoid[size_t(m)].second, w);
    }
  }
  P.excluded() = best.excluded;
  if (!any) return;
  Interval* ci[] = {&result->ci_h_m2, &result->ci_h_m1, &result->ci_h_0, &result->ci_h_1,
                    &result->ci_h_2};
  for (size_t j = 0; j < power.size(); ++j) *ci[j] = power[j].Result(w_best);
  for (size_t k = 0; k < gm_q.size(); ++k)
    result->ci_gauss_markov[k] = {gm_q[k].Result(w_best), gm_t[k].Result(w_best)};
  for (size_t k = 0; k < sin_a.size(); ++k)
    result->ci_sinusoids[k] = {sin_a[k].Result(w_best), sin_f[k].Result(w_best)};
}

}  // namespace mocapnoise::fit_internal
