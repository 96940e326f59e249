// Correlation of log-AVAR estimates at adjacent octave taus over simulated records, which the
// fit's bootstrap uses (core/fit/fit.cc). Usage: octave_correlation [REPLICATES]
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

int main(int argc, char** argv) {
  using namespace mocapnoise;
  const int replicates = argc > 1 ? std::atoi(argv[1]) : 300;
  const int64_t n = 1 << 16;
  const double tau0 = 1.0 / 120;
  const char* names[] = {"white FM", "random walk", "T40 'All' mixture"};
  for (int kind = 0; kind < 3; ++kind) {
    NoiseModel m;
    if (kind == 0) m.h_0 = 1e-6;
    if (kind == 1) m.h_m2 = 1e-8;
    if (kind == 2) {
      m.h_0 = 1.4e-6;
      m.h_m2 = 4.6e-8;
      m.gauss_markov = {{1.58e-2, 0.1}, {4.72e-3, 1.0}};
    }
    std::vector<int64_t> ms;
    for (int64_t k = 1; k <= n / 8; k *= 2) ms.push_back(k);
    std::vector<std::vector<double>> logs(ms.size());
    for (int r = 0; r < replicates; ++r) {
      auto y = SimulateSeries(m, n, tau0, uint64_t(r) + 1);
      PhaseData d(y, DataType::kFrequency, tau0);
      auto v = EstimateVariances(d, Estimator::kOadev, ms, 1);
      for (size_t i = 0; i < ms.size(); ++i) logs[i].push_back(std::log(v[i].variance));
    }
    std::printf("%-18s corr(ln AVAR(m), ln AVAR(2m)):", names[kind]);
    for (size_t i = 0; i + 1 < ms.size(); ++i) {
      double ma = 0, mb = 0;
      for (int r = 0; r < replicates; ++r) ma += logs[i][size_t(r)], mb += logs[i + 1][size_t(r)];
      ma /= replicates;
      mb /= replicates;
      double sab = 0, saa = 0, sbb = 0;
      for (int r = 0; r < replicates; ++r) {
        double a = logs[i][size_t(r)] - ma, b = logs[i + 1][size_t(r)] - mb;
        sab += a * b, saa += a * a, sbb += b * b;
      }
      std::printf(" m%lld %.2f", static_cast<long long>(ms[i]), sab / std::sqrt(saa * sbb));
    }
    std::printf("\n");
  }
}
