// Parametric bootstrap on the AVAR curve: correlated log-normal replicates of the fitted
// model, each refitted by BOBYQA from the fitted correlation times.

#include "fit/bootstrap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fit/polish.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise::fit_internal {

namespace {

// Salt on FitOptions::seed, so the bootstrap's stream differs from sa-aco's with that seed.
constexpr uint64_t kSeedSalt = 0xB007u;
// Adjacent octave estimates are correlated: log-AVAR correlation 0.5 for white FM and 0.88
// for random walk, measured over 300 simulated records (bench/octave_correlation).
constexpr double kRhoWhiteFm = 0.5;
constexpr double kRhoRandomWalk = 0.88;
// BOBYQA evaluations a replicate: it starts at the answer, so far fewer than the fit's own.
constexpr int kReplicateEvaluations = 300;
// Fewer finite replicates than this give no intervals.
constexpr size_t kMinReplicates = 10;
// The 95 % interval's percentiles.
constexpr double kLowerPercentile = 0.025, kUpperPercentile = 0.975;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double frac = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - frac) + v[i + 1] * frac : v[i];
}

// The model's parameters in FitResult's interval order: h_m2 .. h_2, drift, (qc, T_c) per GM
// term, (amplitude, f0) per sinusoid.
std::vector<double> Flatten(const NoiseModel& m) {
  std::vector<double> v = {m.h_m2, m.h_m1, m.h_0, m.h_1, m.h_2, m.drift};
  for (const auto& g : m.gauss_markov) {
    v.push_back(g.qc);
    v.push_back(g.tc_s);
  }
  for (const auto& s : m.sinusoids) {
    v.push_back(s.amplitude);
    v.push_back(s.f0_hz);
  }
  return v;
}

// One replicate curve from a log-normal AR(1) across the grid: each point's spread from its
// EDF, the correlation with its neighbour from the fitted model's local slope
// (alpha = -mu - 1), so intervals are not falsely narrow.
class ReplicateCurve {
 public:
  ReplicateCurve(const FitData& data, const std::vector<double>& model)
      : model_(model), rho_(model.size(), 0.0), sig_(model.size()), target_(model.size()) {
    const size_t n = model.size();
    for (size_t i = 0; i < n; ++i) {
      // s / M has variance 2 / nu (chi-square); the log-normal with that variance.
      sig_[i] = std::sqrt(std::log(1 + 2 / data.edf[i]));
      if (i == 0) continue;
      const double mu =
          std::log(model[i] / model[i - 1]) / std::log(data.tau_s[i] / data.tau_s[i - 1]);
      const double alpha = std::clamp(-mu - 1, -2.0, 0.0);  // random walk .. white FM
      rho_[i] = kRhoWhiteFm + (kRhoRandomWalk - kRhoWhiteFm) * (-alpha / 2);
    }
  }

  const std::vector<double>& Draw(Rng& rng) {
    double z = 0;
    for (size_t i = 0; i < model_.size(); ++i) {
      const double e = rng.Normal();
      z = i == 0 ? e : rho_[i] * z + std::sqrt(1 - rho_[i] * rho_[i]) * e;
      target_[i] = model_[i] * std::exp(sig_[i] * z - sig_[i] * sig_[i] / 2);
    }
    return target_;
  }

 private:
  const std::vector<double>& model_;
  std::vector<double> rho_, sig_, target_;
};

void SetIntervals(const std::vector<std::vector<double>>& draws, FitResult* result) {
  auto ci = [&](size_t idx) {
    std::vector<double> col;
    for (const auto& d : draws) col.push_back(d[idx]);
    return Interval{Percentile(col, kLowerPercentile), Percentile(col, kUpperPercentile)};
  };
  result->has_ci = true;
  result->ci_h_m2 = ci(0);
  result->ci_h_m1 = ci(1);
  result->ci_h_0 = ci(2);
  result->ci_h_1 = ci(3);
  result->ci_h_2 = ci(4);
  result->ci_drift = ci(5);
  size_t idx = 6;
  for (int k = 0; k < result->gm; ++k, idx += 2)
    result->ci_gauss_markov.push_back({ci(idx), ci(idx + 1)});
  for (int j = 0; j < result->sin; ++j, idx += 2)
    result->ci_sinusoids.push_back({ci(idx), ci(idx + 1)});
}

}  // namespace

void AddBootstrapIntervals(Problem& P, const StructureFit& best, const FitData& data,
                           const FitOptions& o, ProgressSink* sink, FitResult* result) {
  Rng rng(o.seed ^ kSeedSalt);
  std::vector<std::vector<double>> draws;  // per replicate: Flatten of its model
  ReplicateCurve curve(data, best.eval.model);
  Theta seeds_best;
  seeds_best.f0_hz = best.theta.f0_hz;
  for (int b = 0; b < o.bootstrap; ++b) {
    if (sink && sink->Cancelled()) break;
    const std::vector<double>& target = curve.Draw(rng);
    P.set_target(&target);
    P.excluded() = best.excluded;
    StructureFit f =
        Polish(P, best.structure, best.theta, seeds_best, kReplicateEvaluations, nullptr);
    P.set_target(nullptr);
    if (!std::isfinite(f.eval.objective)) continue;
    draws.push_back(Flatten(ToModel(f, o.drift)));
  }
  P.excluded() = best.excluded;
  if (draws.size() >= kMinReplicates) SetIntervals(draws, result);
}

}  // namespace mocapnoise::fit_internal
