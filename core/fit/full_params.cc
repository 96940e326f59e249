// The log10 parameter vector of the SA + ACO_R and LM solvers, with docs/method.md §4.4's bounds.

#include "fit/full_params.h"

#include <algorithm>
#include <cmath>

namespace mocapnoise::fit_internal {

namespace {
// docs/method.md §4.4 paper-mode bounds: power-law h and drift R^2 in [1e-20, 1e-2], q_c in [1e-8,
// 1], A in [1e-6, 1] mm (squared here, as the amplitudes enter the model).
constexpr double kPowerLawMin = 1e-20, kPowerLawMax = 1e-2;
constexpr double kQc2Min = 1e-16, kQc2Max = 1.0;
constexpr double kA2Min = 1e-12, kA2Max = 1.0;
}  // namespace

FullParams FullBounds(const Problem& P, const Structure& st, const Theta& seeds, bool drift) {
  FullParams b;
  auto add = [&](double lo, double hi) {
    b.lo.push_back(std::log10(lo));
    b.hi.push_back(std::log10(hi));
  };
  for (int j = 0; j < kPowerLaws; ++j) add(kPowerLawMin, kPowerLawMax);
  if (drift) add(kPowerLawMin, kPowerLawMax);
  for (int k = 0; k < st.gm; ++k) add(kQc2Min, kQc2Max);
  for (int k = 0; k < st.gm; ++k) add(P.tc_lo(), P.tc_hi());
  for (int j = 0; j < st.sin; ++j) add(kA2Min, kA2Max);
  for (int j = 0; j < st.sin; ++j) {
    add(std::max(P.f_lo(), seeds.f0_hz[size_t(j)] / kF0SeedWindow),
        std::min(P.f_hi(), seeds.f0_hz[size_t(j)] * kF0SeedWindow));
  }
  return b;
}

void SplitFull(const std::vector<double>& x, const Structure& st, bool drift, Theta* th,
               std::vector<double>* c) {
  size_t i = 0;
  c->clear();
  for (int j = 0; j < kPowerLaws + (drift ? 1 : 0); ++j) c->push_back(std::pow(10.0, x[i++]));
  std::vector<double> q2;
  for (int k = 0; k < st.gm; ++k) q2.push_back(std::pow(10.0, x[i++]));
  th->tc_s.clear();
  for (int k = 0; k < st.gm; ++k) th->tc_s.push_back(std::pow(10.0, x[i++]));
  std::vector<double> a2;
  for (int j = 0; j < st.sin; ++j) a2.push_back(std::pow(10.0, x[i++]));
  th->f0_hz.clear();
  for (int j = 0; j < st.sin; ++j) th->f0_hz.push_back(std::pow(10.0, x[i++]));
  c->insert(c->end(), q2.begin(), q2.end());
  c->insert(c->end(), a2.begin(), a2.end());
}

std::vector<double> FullModel(Problem& P, const Structure& st, bool drift,
                              const std::vector<double>& x) {
  Theta th;
  std::vector<double> c;
  SplitFull(x, st, drift, &th, &c);
  P.CountEvaluation();
  return P.ModelFor(th, c);
}

StructureFit FullFit(Problem& P, const Structure& st, bool drift, const std::vector<double>& x) {
  StructureFit out;
  out.structure = st;
  std::vector<double> c;
  SplitFull(x, st, drift, &out.theta, &c);
  out.eval.c = c;
  out.eval.model = P.ModelFor(out.theta, c);
  out.eval.deviance = P.Deviance(out.eval.model);
  out.eval.objective = P.Objective(out.eval.model);
  return out;
}

}  // namespace mocapnoise::fit_internal
