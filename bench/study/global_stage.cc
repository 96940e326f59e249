// The default solver against sa-aco on one forced structure (global_stage.h).

#include "study/global_stage.h"

#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>

#include "util/parallel.h"

namespace mocapnoise::study {

namespace {

std::string Tcs(const FitResult& r) {
  std::string out;
  char buf[64];
  for (const GaussMarkovTerm& g : r.model.gauss_markov) {
    std::snprintf(buf, sizeof buf, " %.3g", g.tc_s);
    out += buf;
  }
  return out;
}

}  // namespace

void RunGlobalCase(GlobalCase& c, const StudyOptions& o) {
  FitOptions fo;
  fo.bootstrap = 0;
  fo.gm = c.gm;
  fo.sin = c.sin;
  c.best_saaco = c.best_saaco_deviance = HUGE_VAL;
  const FitData fd = SimulateCurve(c.row->model, c.seed, o, &fo.f0_seeds_hz);
  try {
    const FitResult d = FitNoiseModel(fd, fo, nullptr);
    c.def_objective = d.summary.objective;
    c.def_parameters = d.summary.parameters;
    c.def_deviance = d.summary.deviance;
    c.def_seconds = d.summary.seconds;
    c.def_tc = Tcs(d);
    if (!d.summary.usable()) c.note = "default fit not usable: " + d.summary.message;
    for (int s = 1; s <= kSaAcoSeeds; ++s) {
      FitOptions so = fo;
      so.method = FitMethod::kSaAco;
      so.seed = uint64_t(s);
      const FitResult r = FitNoiseModel(fd, so, nullptr);
      if (r.summary.usable() && r.summary.objective < c.best_saaco) {
        c.best_saaco = r.summary.objective;
        c.saaco_parameters = r.summary.parameters;
        c.best_saaco_deviance = r.summary.deviance;
        c.saaco_tc = Tcs(r);
      }
      c.saaco_seconds += r.summary.seconds;
    }
  } catch (const std::exception& e) {
    c.note = e.what();
  }
}

void RunGlobalCases(std::vector<GlobalCase>& cases, const StudyOptions& o) {
  std::mutex print;
  util::ParallelFor(cases.size(), o.threads, [&](size_t i) {
    RunGlobalCase(cases[i], o);
    const std::lock_guard<std::mutex> lock(print);
    std::fprintf(stderr, ".");
  });
  std::fprintf(stderr, "\n");
}

}  // namespace mocapnoise::study
