// The change-point test of the dynamic Allan deviation and the Hampel filter's gross events
// (docs/method.md §12).

#include <algorithm>
#include <cmath>
#include <limits>

#include "mocapnoise/dynamic.h"
#include "mocapnoise/study.h"  // NormalUpperQuantile

namespace mocapnoise {

namespace {

// Paulson's approximation (A&S 26.6.15): for F ~ F(nu1, nu2), this is about N(0, 1).
double PaulsonZ(double f, double nu1, double nu2) {
  const double a = 2 / (9 * nu1), b = 2 / (9 * nu2);
  const double c = std::cbrt(f);
  return ((1 - b) * c - (1 - a)) / std::sqrt(a + b * c * c);
}

struct Cell {
  double t_s, tau_s;
  int64_t m;
  double ratio, z;
};

bool Testable(const DeviationPoint& p) {
  return p.terms > 0 && p.dev > 0 && std::isfinite(p.dev) && std::isfinite(p.edf) &&
         p.edf >= kMinChangeEdf;
}

const std::vector<DeviationPoint>* CurveOf(const DynamicWindow& w, Estimator e) {
  for (const auto& [est, points] : w.curves) {
    if (est == e) return &points;
  }
  return nullptr;
}

}  // namespace

double VarianceChangeZ(double var_b, double nu_b, double var_a, double nu_a) {
  const double f = var_b / var_a;
  // Each side from its own tail: F(nu_b, nu_a) above 1, 1/F ~ F(nu_a, nu_b) below.
  return f >= 1 ? PaulsonZ(f, nu_b, nu_a) : -PaulsonZ(1 / f, nu_a, nu_b);
}

void FindChangePoints(const DynamicPlan& plan, double rate_hz, Estimator estimator,
                      double false_alarm, DynamicResult& result) {
  const double tau0 = 1.0 / rate_hz;
  const auto& windows = result.windows;
  // Window j against the first window that does not overlap it.
  const int64_t q = (plan.window_samples + plan.step_samples - 1) / plan.step_samples;
  std::vector<Cell> cells;
  for (int64_t j = 0; j + q < int64_t(windows.size()); ++j) {
    const DynamicWindow& a = windows[size_t(j)];
    const DynamicWindow& b = windows[size_t(j + q)];
    const auto* ca = CurveOf(a, estimator);
    const auto* cb = CurveOf(b, estimator);
    if (!ca || !cb) continue;
    const double t_s = 0.5 * double(a.first_sample + plan.window_samples + b.first_sample) * tau0;
    // Both curves are in increasing m; gaps can leave a factor out of one of them.
    auto pb = cb->begin();
    for (const DeviationPoint& pa : *ca) {
      while (pb != cb->end() && pb->m < pa.m) ++pb;
      if (pb == cb->end()) break;
      if (pb->m != pa.m || !Testable(pa) || !Testable(*pb)) continue;
      const double z = VarianceChangeZ(pb->dev * pb->dev, pb->edf, pa.dev * pa.dev, pa.edf);
      cells.push_back({t_s, pa.tau_s, pa.m, pb->dev / pa.dev, z});
    }
  }
  result.tested = estimator;
  result.false_alarm = false_alarm;
  result.tests = int64_t(cells.size());
  result.change_points.clear();
  if (cells.empty()) {
    result.z_threshold = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  // Bonferroni, two-sided: P(|Z| > z*) = false_alarm / tests.
  result.z_threshold = NormalUpperQuantile(false_alarm / (2 * double(cells.size())));
  const double window_s = double(plan.window_samples) * tau0;
  std::vector<const Cell*> group;
  auto flush = [&] {
    if (group.empty()) return;
    const Cell* peak = *std::max_element(group.begin(), group.end(), [](auto* x, auto* y) {
      return std::abs(x->z) < std::abs(y->z);
    });
    ChangePoint cp{peak->t_s, peak->tau_s, peak->m, peak->ratio, peak->z, {}};
    for (const Cell* c : group) cp.taus_s.push_back(c->tau_s);
    std::sort(cp.taus_s.begin(), cp.taus_s.end());
    cp.taus_s.erase(std::unique(cp.taus_s.begin(), cp.taus_s.end()), cp.taus_s.end());
    result.change_points.push_back(std::move(cp));
    group.clear();
  };
  // A change at T moves every pair whose windows reach T, boundaries within one window of it:
  // significant cells less than a window apart are one change.
  for (const Cell& c : cells) {
    if (std::abs(c.z) <= result.z_threshold) continue;
    if (!group.empty() && c.t_s - group.back()->t_s >= window_s) flush();
    group.push_back(&c);
  }
  flush();
}

std::vector<GrossEvent> GroupGrossEvents(std::span<const int64_t> replaced, double rate_hz,
                                         int64_t gap_samples, int64_t* total) {
  std::vector<GrossEvent> events;
  int64_t count = 0;
  int64_t last = 0;
  GrossEvent current;
  const double tau0 = 1.0 / rate_hz;
  auto close = [&] {
    current.t_end_s = double(last) * tau0;
    if (events.size() < kMaxGrossEvents) events.push_back(current);
    ++count;
  };
  for (size_t i = 0; i < replaced.size(); ++i) {
    const int64_t s = replaced[i];
    if (i > 0 && s - last < gap_samples) {
      ++current.samples;
    } else {
      if (i > 0) close();
      current = GrossEvent{double(s) * tau0, 0, s, 1};
    }
    last = s;
  }
  if (!replaced.empty()) close();
  if (total) *total = count;
  return events;
}

}  // namespace mocapnoise
