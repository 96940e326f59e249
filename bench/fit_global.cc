// Issue 10, acceptance 2: does the default solver's global stage miss? On synthetic recordings of
// the cleaned paper rows with K = 2..4 Gauss-Markov terms, the structure forced to the truth
// (--gm K --sin J), the default solver's objective against the lowest of sa-aco with 5 seeds
// (same objective: the default GLS weights). Prints one table row per recording and the worst
// ratio; exit 1 when a ratio exceeds 1.001.
// Usage: fit_global [--seeds N] [--samples N] [--threads N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>

#include "study/fit_study.h"
#include "util/parallel.h"

using namespace mocapnoise;
using namespace mocapnoise::study;

namespace {

constexpr double kAllowedRatio = 1.001;
constexpr int kSaAcoSeeds = 5;

struct Case {
  const CleanedRow* row = nullptr;
  uint64_t seed = 0;
  double def_objective = 0, best_saaco = HUGE_VAL, def_seconds = 0, saaco_seconds = 0;
  std::string note;
};

void RunCase(Case& c, const StudyOptions& o) {
  FitOptions fo;
  fo.bootstrap = 0;
  fo.gm = int(c.row->model.gauss_markov.size());
  fo.sin = int(c.row->model.sinusoids.size());
  const FitData fd = SimulateCurve(c.row->model, c.seed, o, &fo.f0_seeds_hz);
  try {
    const FitResult d = FitNoiseModel(fd, fo, nullptr);
    c.def_objective = d.summary.objective;
    c.def_seconds = d.summary.seconds;
    for (int s = 1; s <= kSaAcoSeeds; ++s) {
      FitOptions so = fo;
      so.method = FitMethod::kSaAco;
      so.seed = uint64_t(s);
      const FitResult r = FitNoiseModel(fd, so, nullptr);
      if (r.summary.usable()) c.best_saaco = std::min(c.best_saaco, r.summary.objective);
      c.saaco_seconds += r.summary.seconds;
    }
  } catch (const std::exception& e) {
    c.note = e.what();
  }
}

}  // namespace

int main(int argc, char** argv) {
  StudyOptions o;
  o.seeds = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--seeds") o.seeds = std::atoi(argv[i + 1]);
    if (a == "--samples") o.samples = std::atoll(argv[i + 1]);
    if (a == "--threads") o.threads = std::atoi(argv[i + 1]);
  }
  std::vector<CleanedRow> rows;
  for (const PaperRow& p : PaperAllRows()) {
    CleanedRow c = CleanRow(p, o.samples, o.rate_hz);
    const size_t k = c.model.gauss_markov.size();
    if (c.valid && k >= 2 && k <= 4) rows.push_back(std::move(c));
  }
  std::vector<Case> cases;
  for (const CleanedRow& r : rows) {
    for (int s = 0; s < o.seeds; ++s) {
      Case c;
      c.row = &r;
      c.seed = o.first_seed + uint64_t(s);
      cases.push_back(c);
    }
  }
  std::mutex print;
  util::ParallelFor(cases.size(), o.threads, [&](size_t i) {
    RunCase(cases[i], o);
    const std::lock_guard<std::mutex> lock(print);
    std::fprintf(stderr, ".");
  });
  std::fprintf(stderr, "\n");
  std::printf("%-26s %4s %3s %3s %14s %14s %9s %8s %8s\n", "row", "seed", "K", "J", "default obj",
              "sa-aco best", "ratio", "def s", "saaco s");
  double worst = 0;
  int failed = 0;
  for (const Case& c : cases) {
    const double ratio = c.def_objective / c.best_saaco;
    worst = std::max(worst, ratio);
    failed += !(ratio <= kAllowedRatio);
    std::printf("%-26s %4llu %3zu %3zu %14.6g %14.6g %9.5f %8.3f %8.3f %s\n", c.row->name.c_str(),
                static_cast<unsigned long long>(c.seed), c.row->model.gauss_markov.size(),
                c.row->model.sinusoids.size(), c.def_objective, c.best_saaco, ratio, c.def_seconds,
                c.saaco_seconds, c.note.c_str());
  }
  std::printf("%zu recordings; worst default / best sa-aco objective %.5f; %d above %.3f\n",
              cases.size(), worst, failed, kAllowedRatio);
  return failed ? 1 : 0;
}
