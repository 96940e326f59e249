// The 'All' rows of Tables A1-A3 as printed, and their cleaning (docs/method.md §1.5 item 12).

#include "study/paper_rows.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mocapnoise::study {

namespace {

// The sinusoid AVAR peaks near tau = 0.371 / f0 (docs/method.md §4.2).
constexpr double kSinusoidPeakTauF0 = 0.371;
// GM terms printed with T_c within 1 % are one term.
constexpr double kSameTcLog = 0.01;
// The fitter separates neighbouring correlation times by at least this factor.
constexpr double kMinTcRatio = 3.0;
// The paper's upper bounds on q_c (mm s^-1/2) and A (mm).
constexpr double kMaxAmplitude = 1.0;

PaperRow Row(std::string name, double h_m2, double h_m1, double h_0, double h_1, double h_2,
             std::vector<GaussMarkovTerm> gm, std::vector<SinusoidTerm> sin = {}) {
  PaperRow r;
  r.name = std::move(name);
  r.printed.h_m2 = h_m2;
  r.printed.h_m1 = h_m1;
  r.printed.h_0 = h_0;
  r.printed.h_1 = h_1;
  r.printed.h_2 = h_2;
  r.printed.gauss_markov = std::move(gm);
  r.printed.sinusoids = std::move(sin);
  return r;
}

// Largest share of the total AVAR a term's curve reaches on the grid.
double MaxShare(const std::vector<double>& term, const std::vector<double>& total) {
  double s = 0;
  for (size_t i = 0; i < total.size(); ++i) {
    if (total[i] > 0) s = std::max(s, term[i] / total[i]);
  }
  return s;
}

}  // namespace

std::vector<PaperRow> PaperAllRows() {
  std::vector<PaperRow> rows;
  // Table A1 (T40). a) x1: 'All' and '8' are merged on one line; the first values are 'All'.
  rows.push_back(Row(
      "A1a T40 x1 All", 1.55e-10, 2.37e-13, 9.26e-07, 1.35e-13, 5.59e-106,
      {{5.00e-02, 1.00e-02}, {1.33e-02, 2.25e-01}, {2.04e-03, 5.89e+00}, {3.06e-04, 2.00e+03}}));
  rows.push_back(Row("A1b T40 y1 All", 4.59e-08, 6.11e-22, 1.40e-06, 3.91e-22, 1.47e-157,
                     {{1.58e-02, 1.00e-01}, {4.72e-03, 1.00e+00}, {6.36e-12, 6.21e+02}},
                     {{1.75e-03, 5.00e-02}}));
  rows.push_back(
      Row("A1c T40 z1 All", 3.23e-09, 4.20e-12, 1.26e-06, 1.04e-13, 3.12e-198,
          {{1.87e-02, 1.00e-01}, {6.76e-03, 5.10e-01}, {1.69e-03, 7.75e+00}, {1.70e-04, 4.43e+02}},
          {{3.56e-03, 1.44e+01}}));
  rows.push_back(Row(
      "A1d T40 x2 All", 3.87e-09, 2.76e-49, 1.13e-06, 1.48e-49, 1.15e-233,
      {{1.16e-02, 1.20e-01}, {7.82e-03, 3.20e-01}, {1.84e-03, 6.67e+00}, {1.58e-04, 2.00e+03}}));
  rows.push_back(Row("A1e T40 y2 All", 4.60e-08, 1.19e-22, 1.29e-06, 2.56e-23, 1.83e-163,
                     {{1.55e-02, 1.00e-01}, {4.85e-03, 1.00e+00}, {1.78e-12, 6.32e+02}},
                     {{1.34e-03, 3.69e-02}}));
  rows.push_back(
      Row("A1f T40 z2 All", 6.01e-09, 2.51e-19, 1.11e-06, 1.10e-19, 1.56e-25,
          {{7.49e-02, 1.00e-02}, {1.56e-02, 1.98e-01}, {2.20e-03, 5.61e+00}, {5.15e-11, 4.07e+02}},
          {{1.08e-03, 1.70e-01}}));
  rows.push_back(
      Row("A1g T40 distance All", 1.11e-09, 3.69e-16, 2.13e-06, 3.64e-17, 1.37e-20,
          {{1.63e-02, 1.63e-01}, {1.77e-03, 4.95e+00}, {2.78e-04, 2.18e+02}, {6.50e-10, 7.88e+02}},
          {{1.56e-03, 3.14e+00}}));
  // Table A2 (Bonita).
  rows.push_back(Row("A2a Bonita x1 All", 1.51e-07, 5.10e-14, 1.08e-04, 4.69e-07, 9.44e-24,
                     {{2.03e-01, 4.23e-02}, {8.49e-07, 4.32e+02}, {5.23e-03, 5.84e+02}}));
  rows.push_back(Row("A2b Bonita y1 All", 3.05e-07, 3.40e-15, 5.03e-05, 5.84e-08, 1.16e-34,
                     {{6.69e-02, 4.23e-02}, {8.00e-03, 1.00e+00}, {1.89e-03, 2.80e+02}}));
  rows.push_back(Row(
      "A2c Bonita z1 All", 1.58e-07, 1.14e-14, 8.87e-05, 2.07e-14, 2.67e-231,
      {{1.12e-01, 6.35e-02}, {7.39e-08, 2.01e+00}, {2.59e-05, 4.44e+02}, {4.81e-03, 4.44e+02}}));
  rows.push_back(Row("A2d Bonita x2 All", 2.84e-08, 1.72e-15, 3.75e-05, 4.99e-16, 6.55e-278,
                     {{6.39e-02, 9.30e-02}, {2.06e-07, 1.96e+02}, {3.80e-03, 2.89e+02}}));
  rows.push_back(Row("A2e Bonita y2 All", 2.49e-07, 8.04e-16, 2.97e-05, 1.15e-16, 9.63e-203,
                     {{6.98e-02, 9.21e-02}, {4.87e-03, 5.87e+01}, {6.49e-10, 7.55e+02}}));
  rows.push_back(Row(
      "A2f Bonita z2 All", 1.09e-07, 2.60e-16, 2.66e-05, 5.01e-15, 1.27e-17,
      {{6.71e-02, 7.44e-02}, {1.92e-08, 3.79e+00}, {2.06e-07, 3.26e+02}, {4.26e-03, 2.72e+02}}));
  rows.push_back(Row("A2g Bonita distance All", 3.66e-07, 1.07e-14, 1.42e-04, 9.68e-07, 1.64e-57,
                     {{2.71e-01, 3.80e-02}, {3.60e-06, 5.77e+02}, {4.54e-03, 6.29e+02}}));
  // Table A3 (Vantage). a) x1 and f) z2: 'All' and '9' merged; the first values are 'All'.
  rows.push_back(Row("A3a Vantage x1 All", 6.91e-08, 7.58e-14, 3.21e-05, 2.33e-12, 2.26e-10,
                     {{6.88e-02, 6.10e-02}, {5.97e-08, 5.30e+01}, {6.38e-04, 2.00e+03}}));
  rows.push_back(Row("A3b Vantage y1 All", 3.30e-07, 6.68e-13, 4.46e-05, 1.52e-06, 2.29e-14,
                     {{1.89e-01, 2.50e-02}, {1.38e-07, 8.61e+01}, {6.44e-08, 1.78e+03}}));
  rows.push_back(Row("A3c Vantage z1 All", 5.06e-08, 7.72e-06, 1.96e-04, 1.28e-06, 1.12e-09,
                     {{1.83e-01, 3.52e-02}, {3.07e-03, 1.38e+01}, {1.69e-03, 3.83e+02}}));
  rows.push_back(Row("A3d Vantage x2 All", 3.57e-07, 1.72e-18, 2.09e-05, 8.51e-07, 2.86e-20,
                     {{2.88e-01, 4.36e-02}, {4.83e-03, 5.00e+00}, {2.06e-10, 7.50e+02}}));
  rows.push_back(Row("A3e Vantage y2 All", 7.00e-07, 7.81e-20, 3.31e-05, 1.10e-06, 8.52e-24,
                     {{3.27e-01, 4.45e-02}, {5.71e-03, 1.00e+00}, {4.57e-11, 7.57e+02}}));
  rows.push_back(Row("A3f Vantage z2 All", 8.45e-07, 1.28e-17, 4.79e-05, 2.33e-06, 1.28e-20,
                     {{4.92e-01, 4.36e-02}, {8.16e-03, 5.60e+00}, {4.33e-10, 1.57e+02}}));
  rows.push_back(Row("A3g Vantage distance All", 3.29e-07, 5.09e-16, 6.21e-05, 1.55e-06, 3.77e-213,
                     {{3.32e-01, 4.36e-02}, {4.34e-03, 5.00e+00}, {1.71e-09, 8.56e+02}}));
  return rows;
}

CleanedRow CleanRow(const PaperRow& row, int64_t samples, double rate_hz) {
  CleanedRow out;
  out.name = row.name;
  const double tau0_s = 1 / rate_hz;
  ModelGrid grid;
  grid.tau0_s = tau0_s;
  std::vector<double> tau_s;
  for (int64_t m = 1; m <= samples / 4; m *= 2) tau_s.push_back(double(m) * tau0_s);
  NoiseModel m = row.printed;
  // Merge GM terms with the same printed T_c.
  std::sort(m.gauss_markov.begin(), m.gauss_markov.end(),
            [](const auto& a, const auto& b) { return a.tc_s < b.tc_s; });
  std::vector<GaussMarkovTerm> merged;
  for (const GaussMarkovTerm& g : m.gauss_markov) {
    if (!merged.empty() && std::abs(std::log(g.tc_s / merged.back().tc_s)) < kSameTcLog) {
      merged.back().qc = std::hypot(merged.back().qc, g.qc);
    } else {
      merged.push_back(g);
    }
  }
  m.gauss_markov = merged;
  const std::vector<double> total = TotalAvar(m, tau_s, grid);
  auto share = [&](double (*column)(double, const ModelGrid&), double c) {
    std::vector<double> v;
    for (double t : tau_s) v.push_back(c * column(t, grid));
    return MaxShare(v, total);
  };
  if (share(RandomWalkAvar, m.h_m2) < kNegligibleShare) m.h_m2 = 0;
  if (share(FlickerAvar, m.h_m1) < kNegligibleShare) m.h_m1 = 0;
  if (share(WhiteAvar, m.h_0) < kNegligibleShare) m.h_0 = 0;
  if (share(BlueAvar, m.h_1) < kNegligibleShare) m.h_1 = 0;
  if (share(VioletAvar, m.h_2) < kNegligibleShare) m.h_2 = 0;
  std::erase_if(m.gauss_markov, [&](const GaussMarkovTerm& g) {
    std::vector<double> v;
    for (double t : tau_s) v.push_back(g.qc * g.qc * GaussMarkovAvar(t, g.tc_s, grid));
    return MaxShare(v, total) < kNegligibleShare;
  });
  std::erase_if(m.sinusoids, [&](const SinusoidTerm& s) {
    std::vector<double> v;
    for (double t : tau_s) v.push_back(s.amplitude * s.amplitude * SinusoidAvar(t, s.f0_hz, grid));
    return MaxShare(v, total) < kNegligibleShare;
  });
  out.model = m;
  const double tc_lo = std::max(2 * tau0_s, tau_s.front() / 2), tc_hi = tau_s.back() / 2;
  auto reject = [&](std::string why) {
    out.reason = std::move(why);
    return out;
  };
  for (size_t k = 0; k < m.gauss_markov.size(); ++k) {
    const GaussMarkovTerm& g = m.gauss_markov[k];
    if (g.tc_s < tc_lo || g.tc_s > tc_hi)
      return reject("T_c = " + std::to_string(g.tc_s) + " s outside the fit's bounds");
    if (g.qc > kMaxAmplitude) return reject("q_c above the paper's bound 1");
    if (k > 0 && g.tc_s < kMinTcRatio * m.gauss_markov[k - 1].tc_s)
      return reject("T_c " + std::to_string(m.gauss_markov[k - 1].tc_s) + " and " +
                    std::to_string(g.tc_s) + " s closer than a factor 3");
  }
  const double f_lo = 2 / (double(samples) * tau0_s), f_hi = kSinusoidPeakTauF0 / tau0_s;
  for (const SinusoidTerm& s : m.sinusoids) {
    if (s.f0_hz < f_lo || s.f0_hz > f_hi) return reject("f0 outside [2/T, 0.371/tau0]");
    if (s.amplitude > kMaxAmplitude) return reject("A above the paper's bound 1 mm");
  }
  out.valid = true;
  return out;
}

}  // namespace mocapnoise::study
