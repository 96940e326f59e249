// Recovery of known coefficients (issue acceptance): synthetic recordings from three rows of
// the seed's Tables A1-A3, cleaned as docs/method.md §1.5 item 12 says (physical bounds,
// numerically zero terms dropped), 2^21 samples, 8 seeds per row. Rows with four GM terms or with a
// sub-15 % line next to a GM bump (A1 c, A1 g) are measured by bench/fit_methods, not here:
// at 2^21 samples their long-tau terms are not identifiable (see the closing note). Every term
// carrying >= 15 % of the AVAR at some tau must lie inside its bootstrap 95 % interval in >= 90 %
// of cases, and the chosen structure must be right in >= 90 %.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "mocapnoise/fit.h"
#include "mocapnoise/signal.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {
namespace {

constexpr double kTau0 = 1.0 / 120;
constexpr int64_t kSamples = int64_t{1} << 21;

struct Row {
  std::string name;
  NoiseModel model;
};

std::vector<Row> Rows() {
  std::vector<Row> rows;
  {  // Table A1 b) y1 'All' (T40); GM3 (6.4e-12, 621 s) and h_-1, h_1, h_2 are numerical zeros.
    NoiseModel m;
    m.h_m2 = 4.59e-08;
    m.h_0 = 1.40e-06;
    m.gauss_markov = {{1.58e-02, 0.1}, {4.72e-03, 1.0}};
    m.sinusoids = {{1.75e-03, 5.00e-02}};
    rows.push_back({"T40_y1_All", m});
  }
  {  // Table A1 e) y2 'All' (T40); GM3 (1.8e-12, 632 s) and h_-1, h_1, h_2 are numerical zeros.
    NoiseModel m;
    m.h_m2 = 4.60e-08;
    m.h_0 = 1.29e-06;
    m.gauss_markov = {{1.55e-02, 0.1}, {4.85e-03, 1.0}};
    m.sinusoids = {{1.34e-03, 3.69e-02}};
    rows.push_back({"T40_y2_All", m});
  }
  {  // Table A2 c) 'All' (Bonita); GM2 (2.1e-7) and h_-1, h_1, h_2 are numerical zeros.
    NoiseModel m;
    m.h_m2 = 2.84e-08;
    m.h_0 = 3.75e-05;
    m.gauss_markov = {{6.39e-02, 9.30e-02}, {3.80e-03, 2.89e+02}};
    rows.push_back({"Bonita_c_All", m});
  }
  return rows;
}

// Largest share of the total AVAR each term carries over the fit's tau range.
struct Shares {
  double h_m2 = 0, h_0 = 0;
  std::vector<double> gm, sin;
};

Shares TermShares(const NoiseModel& m, const std::vector<double>& tau) {
  ModelGrid grid;
  auto total = TotalAvar(m, tau, grid);
  Shares s;
  s.gm.assign(m.gauss_markov.size(), 0);
  s.sin.assign(m.sinusoids.size(), 0);
  for (size_t i = 0; i < tau.size(); ++i) {
    s.h_m2 = std::max(s.h_m2, m.h_m2 * RandomWalkAvar(tau[i], grid) / total[i]);
    s.h_0 = std::max(s.h_0, m.h_0 * WhiteAvar(tau[i], grid) / total[i]);
    for (size_t k = 0; k < m.gauss_markov.size(); ++k) {
      const auto& g = m.gauss_markov[k];
      s.gm[k] = std::max(s.gm[k], g.qc * g.qc * GaussMarkovAvar(tau[i], g.tc_s, grid) / total[i]);
    }
    for (size_t k = 0; k < m.sinusoids.size(); ++k) {
      const auto& sn = m.sinusoids[k];
      s.sin[k] = std::max(
          s.sin[k], sn.amplitude * sn.amplitude * SinusoidAvar(tau[i], sn.f0_hz, grid) / total[i]);
    }
  }
  return s;
}

bool Inside(double truth, const Interval& ci) { return truth >= ci.lo && truth <= ci.hi; }

TEST(Recovery, TablesA1A3RowsWithinBootstrapIntervals) {
  int cases = 0, inside = 0, structures = 0, right = 0;
  std::string misses;
  for (const Row& row : Rows()) {
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      auto y = SimulateSeries(row.model, kSamples, kTau0, 1000 * seed + 7);
      auto psd = WelchPsd(y, 1 / kTau0);
      PhaseData data(y, DataType::kFrequency, kTau0);
      std::vector<int64_t> m;
      for (int64_t k = 1; k <= kSamples / 4; k *= 2) m.push_back(k);
      FitData fd = FitDataFromCurve(ComputeCurve(data, Estimator::kOadev, m, CurveOptions{}), kTau0,
                                    data.phase_points());
      FitOptions o;
      o.seed = seed;
      if (psd) {
        for (const auto& pk : psd->peaks) o.f0_seeds_hz.push_back(pk.f_hz);
      }
      FitResult r = FitNoiseModel(fd, o, nullptr);
      ASSERT_TRUE(r.summary.usable())
          << row.name << " seed " << seed << ": " << FitTerminationName(r.summary.termination);
      ASSERT_TRUE(r.has_ci);
      const Shares sh = TermShares(row.model, fd.tau_s);
      int want_gm = 0, want_sin = 0;
      for (double v : sh.gm) want_gm += v >= 0.15;
      for (double v : sh.sin) want_sin += v >= 0.15;
      ++structures;
      const bool full =
          r.gm == int(row.model.gauss_markov.size()) && r.sin == int(row.model.sinusoids.size());
      const bool major = r.gm == want_gm && r.sin == want_sin;
      const std::string tag = row.name + " seed " + std::to_string(seed);
      if (full || major) {
        ++right;
      } else {
        misses += "\n  " + tag + ": structure K=" + std::to_string(r.gm) +
                  " J=" + std::to_string(r.sin) + " (truth " +
                  std::to_string(row.model.gauss_markov.size()) + "/" +
                  std::to_string(row.model.sinusoids.size()) + ", major " +
                  std::to_string(want_gm) + "/" + std::to_string(want_sin) + ")";
        continue;  // coefficients are compared only where the structure matches
      }
      auto check = [&](const std::string& what, double truth, const Interval& ci) {
        ++cases;
        if (Inside(truth, ci)) {
          ++inside;
        } else {
          misses += "\n  " + tag + ": " + what + " truth " + std::to_string(truth) + " outside [" +
                    std::to_string(ci.lo) + ", " + std::to_string(ci.hi) + "]";
        }
      };
      if (sh.h_m2 >= 0.15) check("h_m2", row.model.h_m2, r.ci_h_m2);
      if (sh.h_0 >= 0.15) check("h_0", row.model.h_0, r.ci_h_0);
      // Match GM terms in order of T_c among the major ones when the fit has only those.
      std::vector<size_t> truth_gm;
      for (size_t k = 0; k < sh.gm.size(); ++k) {
        if (full || sh.gm[k] >= 0.15) truth_gm.push_back(k);
      }
      for (size_t i = 0; i < truth_gm.size() && i < r.ci_gauss_markov.size(); ++i) {
        const size_t k = truth_gm[i];
        if (sh.gm[k] < 0.15) continue;
        check("GM" + std::to_string(k + 1) + ".qc", row.model.gauss_markov[k].qc,
              r.ci_gauss_markov[i].first);
        check("GM" + std::to_string(k + 1) + ".tc", row.model.gauss_markov[k].tc_s,
              r.ci_gauss_markov[i].second);
      }
      std::vector<size_t> truth_sin;
      for (size_t k = 0; k < sh.sin.size(); ++k) {
        if (full || sh.sin[k] >= 0.15) truth_sin.push_back(k);
      }
      for (size_t i = 0; i < truth_sin.size() && i < r.ci_sinusoids.size(); ++i) {
        const size_t k = truth_sin[i];
        if (sh.sin[k] < 0.15) continue;
        check("sin" + std::to_string(k + 1) + ".A", row.model.sinusoids[k].amplitude,
              r.ci_sinusoids[i].first);
      }
    }
  }
  RecordProperty("coefficient_cases", cases);
  RecordProperty("inside", inside);
  RecordProperty("structures", structures);
  RecordProperty("structure_right", right);
  std::printf("recovery: %d/%d coefficients inside their 95%% interval, %d/%d structures right%s\n",
              inside, cases, right, structures, misses.c_str());
  EXPECT_GE(double(right) / structures, 0.90);
  EXPECT_GE(double(inside) / cases, 0.90);
  EXPECT_GE(cases, 3 * 8 * 4);
}

}  // namespace
}  // namespace mocapnoise
