// The paper's solver (docs/method.md §4.4): multi-start simulated annealing over every parameter in
// log10 space, refined by ACO_R (Socha & Dorigo 2008).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "fit/full_params.h"
#include "fit/solvers.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise::fit_internal {

namespace {

// Budget like MATLAB's simulannealbnd: 3000 D evaluations a start over 10 starts, plus
// 10000 D for ACO_R (FitOptions::max_evaluations caps it lower); SA gets 3/4 of the budget.
constexpr int64_t kEvaluationsPerDim = 40000;
constexpr int kSaStarts = 10;
// SA's share of the budget, kSaBudgetNumerator / kSaBudgetDenominator: 30000 of the 40000 D.
constexpr int64_t kSaBudgetNumerator = 3, kSaBudgetDenominator = 4;
// Geometric cooling T <- 0.95 T every 20 D moves, down to 1e-9 of the start temperature
// (itself at least 1e-12, so a zero objective still anneals).
constexpr int kSaMovesPerDim = 20;
constexpr double kSaCooling = 0.95;
constexpr double kSaFinalTemperature = 1e-9;
constexpr double kSaMinStartTemperature = 1e-12;
// Gaussian steps of 0.3 of the box times T / T0, never below 1e-4 of that.
constexpr double kSaStepScale = 0.3;
constexpr double kSaMinStep = 1e-4;
// ACO_R: archive k = 50, m = 2 ants, q = 1e-4, xi = 0.85; the archive starts as the SA answer
// jittered by 2 % of the box.
constexpr int kArchive = 50, kAnts = 2;
constexpr double kQ = 1e-4, kXi = 0.85;
constexpr double kArchiveJitter = 0.02;

struct FullObjective {
  Problem& P;
  const Structure& st;
  bool drift;
  double operator()(const std::vector<double>& x) const {
    double obj = P.Objective(FullModel(P, st, drift, x));
    return std::isfinite(obj) ? obj : kNonFiniteObjective;
  }
};

// Multi-start SA: Gaussian steps of length proportional to T, Metropolis acceptance. Returns
// false when cancelled.
bool Anneal(const FullObjective& eval, const FullParams& b, int64_t per_start, Rng& rng,
            ProgressSink* sink, std::vector<double>* best_x, double* best_f) {
  const size_t D = b.lo.size();
  for (int s = 0; s < kSaStarts; ++s) {
    std::vector<double> x(D);
    for (size_t i = 0; i < D; ++i) x[i] = b.lo[i] + rng.Uniform() * (b.hi[i] - b.lo[i]);
    double f = eval(x);
    if (f < *best_f) {  // a start no move improves on is still a candidate
      *best_f = f;
      *best_x = x;
    }
    double T0 = std::max(kSaMinStartTemperature, std::abs(f)), T = T0;
    int64_t used = 1;
    while (used < per_start && T > kSaFinalTemperature * T0) {
      for (size_t mv = 0; mv < kSaMovesPerDim * D && used < per_start; ++mv, ++used) {
        std::vector<double> y = x;
        const double step = std::max(kSaMinStep, T / T0);
        for (size_t i = 0; i < D; ++i) {
          y[i] = std::clamp(y[i] + kSaStepScale * step * (b.hi[i] - b.lo[i]) * rng.Normal(),
                            b.lo[i], b.hi[i]);
        }
        const double fy = eval(y);
        if (fy < f || rng.Uniform() < std::exp(-(fy - f) / T)) {
          x = y;
          f = fy;
        }
        if (f < *best_f) {
          *best_f = f;
          *best_x = x;
        }
      }
      T *= kSaCooling;
      if (sink && sink->Cancelled()) return false;
    }
  }
  return true;
}

// ACO_R from the SA answer until the Problem has counted `budget` evaluations; the best
// archive entry.
std::vector<double> AcoR(const FullObjective& eval, const FullParams& b,
                         const std::vector<double>& best_x, double best_f, int64_t budget, Rng& rng,
                         ProgressSink* sink, bool* cancelled) {
  const size_t D = b.lo.size();
  const int k = kArchive;
  std::vector<std::pair<double, std::vector<double>>> archive;
  archive.emplace_back(best_f, best_x);
  for (int i = 1; i < k; ++i) {
    std::vector<double> x = best_x;
    for (size_t d = 0; d < D; ++d)
      x[d] =
          std::clamp(x[d] + kArchiveJitter * (b.hi[d] - b.lo[d]) * rng.Normal(), b.lo[d], b.hi[d]);
    archive.emplace_back(eval(x), x);
  }
  std::sort(archive.begin(), archive.end(),
            [](const auto& a, const auto& c) { return a.first < c.first; });
  std::vector<double> weight(static_cast<size_t>(k)), cum(static_cast<size_t>(k));
  for (int l = 0; l < k; ++l) {
    weight[size_t(l)] =
        std::exp(-double(l * l) / (2 * kQ * kQ * k * k)) / (kQ * k * std::sqrt(2 * M_PI));
    cum[size_t(l)] = weight[size_t(l)] + (l ? cum[size_t(l - 1)] : 0.0);
  }
  while (eval.P.evaluations() < budget && !*cancelled) {
    for (int a = 0; a < kAnts; ++a) {
      double r = rng.Uniform() * cum.back();
      int l = int(std::lower_bound(cum.begin(), cum.end(), r) - cum.begin());
      l = std::min(l, k - 1);
      std::vector<double> x(D);
      for (size_t d = 0; d < D; ++d) {
        double spread = 0;
        for (int e = 0; e < k; ++e)
          spread += std::abs(archive[size_t(e)].second[d] - archive[size_t(l)].second[d]);
        const double sigma = kXi * spread / (k - 1);
        x[d] = std::clamp(archive[size_t(l)].second[d] + sigma * rng.Normal(), b.lo[d], b.hi[d]);
      }
      archive.emplace_back(eval(x), x);
    }
    std::sort(archive.begin(), archive.end(),
              [](const auto& a, const auto& c) { return a.first < c.first; });
    archive.resize(size_t(k));
    if (sink && sink->Cancelled()) *cancelled = true;
  }
  return archive[0].second;
}

}  // namespace

StructureFit SaAcoFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                      ProgressSink* sink) {
  const FullParams b = FullBounds(P, st, seeds, o.drift);
  const size_t D = b.lo.size();
  Rng rng(o.seed);
  const FullObjective eval{P, st, o.drift};
  const int64_t budget =
      std::min<int64_t>(o.max_evaluations, kEvaluationsPerDim * int64_t(D)) + P.evaluations();
  const int64_t sa_budget = std::min<int64_t>(o.max_evaluations, kEvaluationsPerDim * int64_t(D)) *
                            kSaBudgetNumerator / kSaBudgetDenominator;
  std::vector<double> best_x;
  double best_f = HUGE_VAL;
  bool cancelled = !Anneal(eval, b, sa_budget / kSaStarts, rng, sink, &best_x, &best_f);
  const std::vector<double> x = AcoR(eval, b, best_x, best_f, budget, rng, sink, &cancelled);
  StructureFit out = FullFit(P, st, o.drift, x);
  out.termination = cancelled ? FitTermination::kCancelled : FitTermination::kMaxEvaluations;
  return out;
}

}  // namespace mocapnoise::fit_internal
