// Issue 10, acceptance 2: does the default solver's global stage miss? On synthetic recordings of
// the cleaned paper rows with K = 2..4 Gauss-Markov terms, the structure forced to the truth
// (--gm K --sin J, or --sin J for every row), the default solver's objective against the lowest
// that sa-aco reaches with 5 seeds on the same curve and structure (same objective: the default
// GLS weights; less kDropPenalty a power law the default dropped and sa-aco kept,
// global_stage.h). Prints one table row per recording (objective and Gamma deviance of both)
// and the worst ratio; exit 1 when a ratio exceeds 1.001.
// Usage: fit_global [--seeds N] [--first-seed S] [--rows SUBSTRING] [--sin J] [--samples N]
//                   [--threads N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

#include "study/global_stage.h"

using namespace mocapnoise;
using namespace mocapnoise::study;

int main(int argc, char** argv) {
  StudyOptions o;
  o.seeds = 2;
  std::string filter;
  std::optional<int> sin;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "fit_global: %s needs a value\n", a.c_str());
      return 2;
    }
    const char* v = argv[++i];
    if (a == "--seeds") {
      o.seeds = std::atoi(v);
    } else if (a == "--first-seed") {
      o.first_seed = std::strtoull(v, nullptr, 10);
    } else if (a == "--rows") {
      filter = v;
    } else if (a == "--sin") {
      sin = std::atoi(v);
    } else if (a == "--samples") {
      o.samples = std::atoll(v);
    } else if (a == "--threads") {
      o.threads = std::atoi(v);
    } else {
      std::fprintf(stderr,
                   "usage: fit_global [--seeds N] [--first-seed S] [--rows SUBSTRING] [--sin J] "
                   "[--samples N] [--threads N]\n");
      return 2;
    }
  }
  std::vector<CleanedRow> rows;
  for (const PaperRow& p : PaperAllRows()) {
    if (!filter.empty() && p.name.find(filter) == std::string::npos) continue;
    CleanedRow c = CleanRow(p, o.samples, o.rate_hz);
    const size_t k = c.model.gauss_markov.size();
    if (c.valid && k >= 2 && k <= 4) rows.push_back(std::move(c));
  }
  std::vector<GlobalCase> cases;
  for (const CleanedRow& r : rows) {
    for (int s = 0; s < o.seeds; ++s) {
      GlobalCase c;
      c.row = &r;
      c.seed = o.first_seed + uint64_t(s);
      c.gm = int(r.model.gauss_markov.size());
      c.sin = sin.value_or(int(r.model.sinusoids.size()));
      cases.push_back(c);
    }
  }
  RunGlobalCases(cases, o);
  std::printf("%-26s %4s %2s %2s %12s %12s %9s %10s %10s %7s %7s\n", "row", "seed", "K", "J",
              "default obj", "sa-aco best", "ratio", "def dev", "sa-aco dev", "def s", "saaco s");
  double worst = 0;
  int failed = 0;
  for (const GlobalCase& c : cases) {
    const double ratio = c.ratio();
    worst = std::max(worst, ratio);
    failed += !c.ok();
    std::printf("%-26s %4llu %2d %2d %12.6g %12.6g %9.5f %10.5g %10.5g %7.3f %7.3f %s\n",
                c.row->name.c_str(), static_cast<unsigned long long>(c.seed), c.gm, c.sin,
                c.def_objective, c.best_saaco, ratio, c.def_deviance, c.best_saaco_deviance,
                c.def_seconds, c.saaco_seconds, c.note.c_str());
    if (!c.ok()) {
      std::printf("    T_c default:%s; sa-aco:%s; parameters %d / %d\n", c.def_tc.c_str(),
                  c.saaco_tc.c_str(), c.def_parameters, c.saaco_parameters);
    }
  }
  std::printf("%zu recordings; worst default / best sa-aco objective %.5f; %d above %.3f\n",
              cases.size(), worst, failed, kAllowedObjectiveRatio);
  return failed ? 1 : 0;
}
