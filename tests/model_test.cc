// The noise model against docs/method.md §8's reference table (Table A1 b) y1 'All', T40), in its
// continuous (F1) and sampled-exact (F3) forms, plus closed-form identities of §1.

#include "mocapnoise/model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "mocapnoise/error.h"

namespace mocapnoise {
namespace {

NoiseModel ReferenceModel() {
  NoiseModel m;
  m.h_m2 = 4.59e-08;
  m.h_m1 = 6.11e-22;
  m.h_0 = 1.40e-06;
  m.h_1 = 3.91e-22;
  m.h_2 = 1.47e-157;
  m.gauss_markov = {{1.58e-02, 0.1}, {4.72e-03, 1.0}, {6.36e-12, 621}};
  m.sinusoids = {{1.75e-03, 5.00e-02}};
  return m;
}

TEST(NoiseModel, MethodTableF1PerTermAndTotal) {
  const std::vector<double> tau = {0.01, 0.1, 1, 10, 100};
  const std::map<std::string, std::vector<double>> expected = {
      {"random_walk", {3.0201e-09, 3.0201e-08, 3.0201e-07, 3.0201e-06, 3.0201e-05}},
      {"flicker", {8.4703e-22, 8.4703e-22, 8.4703e-22, 8.4703e-22, 8.4703e-22}},
      {"white", {7.0000e-05, 7.0000e-06, 7.0000e-07, 7.0000e-08, 7.0000e-09}},
      {"blue", {4.9715e-19, 1.1813e-20, 1.8655e-22, 2.5496e-24, 3.2338e-26}},
      {"violet", {6.7024e-153, 6.7024e-155, 6.7024e-157, 6.7024e-159, 6.7024e-161}},
      {"gauss_markov_1", {7.7253e-07, 4.1962e-06, 2.1220e-06, 2.4590e-07, 2.4927e-08}},
      {"gauss_markov_2", {7.3707e-08, 6.8943e-07, 3.7448e-06, 1.8937e-06, 2.1944e-07}},
      {"gauss_markov_3", {1.3894e-25, 1.3482e-24, 1.3467e-23, 1.3322e-22, 1.1970e-21}},
      {"sinusoid_1", {7.5564e-12, 7.5552e-10, 7.4330e-08, 1.2412e-06, 0.0}}};
  ModelGrid grid;
  grid.form = TermForm::kContinuous;
  grid.f_h_hz = 60;
  auto comps = ComponentAvar(ReferenceModel(), tau, grid);
  ASSERT_EQ(comps.size(), expected.size());
  for (const auto& c : comps) {
    SCOPED_TRACE(c.name);
    const auto& want = expected.at(c.name);
    for (size_t i = 0; i < tau.size(); ++i) {
      if (want[i] == 0) {
        EXPECT_LT(c.avar[i], 1e-60) << "sin(5 pi) is a zero of the sinusoid term";
      } else if (c.name == "gauss_markov_3" && i == 0) {
        // tau/Tc = 1.6e-5: Eq. 9 evaluated with plain exp() loses ~10 digits to cancellation,
        // and the table's 1.3894e-25 carries that round-off (3 %); it is 1e-20 of the total.
        // Check against the series q^2 (tau/3 - tau^2/(4 Tc)) instead.
        const double q = 6.36e-12, tc = 621, t = tau[i];
        EXPECT_NEAR(c.avar[i] / (q * q * (t / 3 - t * t / (4 * tc))), 1.0, 1e-9);
      } else {
        EXPECT_NEAR(c.avar[i] / want[i], 1.0, 1e-4) << "tau " << tau[i];
      }
    }
  }
  const std::vector<double> total = {7.0849e-05, 1.1917e-05, 6.9431e-06, 6.4709e-06, 3.0452e-05};
  const std::vector<double> adev = {8.4172e-03, 3.4520e-03, 2.6350e-03, 2.5438e-03, 5.5184e-03};
  auto t = TotalAvar(ReferenceModel(), tau, grid);
  for (size_t i = 0; i < tau.size(); ++i) {
    EXPECT_NEAR(t[i] / total[i], 1.0, 1e-4) << tau[i];
    EXPECT_NEAR(std::sqrt(t[i]) / adev[i], 1.0, 1e-4) << tau[i];
  }
}

TEST(NoiseModel, MethodTableF3SampledExact) {
  ModelGrid grid;  // tau0 = 1/120, sampled forms
  const std::vector<double> m = {1, 12, 120, 1200, 12000};
  const std::vector<double> avar = {8.5094e-05, 1.1946e-05, 6.9450e-06, 6.4710e-06, 3.0452e-05};
  const std::vector<double> adev = {9.2247e-03, 3.4563e-03, 2.6353e-03, 2.5438e-03, 5.5184e-03};
  std::vector<double> tau;
  for (double k : m) tau.push_back(k / 120);
  auto t = TotalAvar(ReferenceModel(), tau, grid);
  for (size_t i = 0; i < m.size(); ++i) {
    EXPECT_NEAR(t[i] / avar[i], 1.0, 1e-4) << "m " << m[i];
    EXPECT_NEAR(std::sqrt(t[i]) / adev[i], 1.0, 1e-4) << "m " << m[i];
  }
}

TEST(NoiseModel, ClosedFormIdentities) {
  ModelGrid cont;
  cont.form = TermForm::kContinuous;
  // GM peak at tau = 1.8926 Tc with AVAR 0.19057 q^2 Tc (docs/method.md §1.2).
  const double tc = 0.7;
  double best = 0, best_tau = 0;
  for (double tau = 0.5 * tc; tau < 4 * tc; tau *= 1.0001) {
    double v = GaussMarkovAvar(tau, tc, cont);
    if (v > best) best = v, best_tau = tau;
  }
  EXPECT_NEAR(best_tau / tc, 1.8926, 1e-3);
  EXPECT_NEAR(best / tc, 0.19057, 1e-4);
  // Asymptotes: q^2 tau / 3 (tau << Tc) and (q Tc)^2 / tau (tau >> Tc).
  EXPECT_NEAR(GaussMarkovAvar(1e-6, 10, cont) / (1e-6 / 3), 1.0, 1e-6);
  EXPECT_NEAR(GaussMarkovAvar(1e5, 1, cont) / (1.0 / 1e5), 1.0, 1e-4);
  // Sampled GM tends to Eq. 9 as tau0/Tc -> 0.
  ModelGrid fine;
  fine.tau0_s = 1e-5;
  EXPECT_NEAR(GaussMarkovAvar(0.3, 1.0, fine) / GaussMarkovAvar(0.3, 1.0, cont), 1.0, 1e-4);
  // Sampled RW is 1.5x the continuous form at m = 1 and 1.0035x at m = 12.
  ModelGrid s;
  EXPECT_NEAR(RandomWalkAvar(1.0 / 120, s) / RandomWalkAvar(1.0 / 120, cont), 1.5, 1e-12);
  EXPECT_NEAR(RandomWalkAvar(12.0 / 120, s) / RandomWalkAvar(12.0 / 120, cont), 1.00347, 1e-5);
  // Sinusoid: exact zeros at tau = n / f0, bump at f0 tau = 0.3710 worth 0.52506 A^2, and the
  // sampled form is (pi f0 tau0 / sin(pi f0 tau0))^2 larger: 1.053 at 15 Hz.
  EXPECT_LT(SinusoidAvar(2.0 / 0.05, 0.05, cont), 1e-30);
  EXPECT_NEAR(SinusoidAvar(0.3710 / 2.0, 2.0, cont), 0.52506, 1e-4);
  EXPECT_NEAR(SinusoidAvar(3.0 / 120, 15, s) / SinusoidAvar(3.0 / 120, 15, cont), 1.0530, 5e-4);
}

// The AR(1) Allan variance from its definition, (1/(2 m^2)) E[(sum of the second m samples -
// sum of the first m)^2] = (1/(2 m^2)) sum_ij h_i h_j R(|i - j|), R(k) = (Tc/2) phi^k, summed in
// long double: an independent check of GaussMarkovAvar's closed form. The sum cancels to
// ~(tau/Tc)^2 of its terms, so it is a reference only where tau/Tc is not small.
double DirectGaussMarkovAvar(int m, double tau0, double tc) {
  const long double phi = std::exp(-static_cast<long double>(tau0) / tc);
  long double sum = 0;
  for (int i = 0; i < 2 * m; ++i) {
    for (int j = 0; j < 2 * m; ++j) {
      const int hi = i < m ? -1 : 1, hj = j < m ? -1 : 1;
      sum += hi * hj * std::pow(phi, std::abs(i - j));
    }
  }
  return static_cast<double>(sum * tc / 2 / (2.0L * m * m));
}

TEST(NoiseModel, SampledGaussMarkovIsTheAr1AllanVarianceToRoundOff) {
  ModelGrid s;  // 120 Hz
  double worst = 0;
  for (int m : {1, 2, 3, 5, 8, 16, 40}) {
    for (double tc_over_tau0 : {0.01, 0.2, 0.5, 1.0, 1.3, 3.0, 10.0, 40.0}) {
      const double tc = tc_over_tau0 * s.tau0_s;
      const double ours = GaussMarkovAvar(m * s.tau0_s, tc, s);
      const double direct = DirectGaussMarkovAvar(m, s.tau0_s, tc);
      worst = std::max(worst, std::abs(ours / direct - 1));
      EXPECT_NEAR(ours / direct, 1.0, 1e-13) << "m " << m << " Tc/tau0 " << tc_over_tau0;
    }
  }
  std::printf("worst relative difference from the direct sum: %.2e\n", worst);
  // Tc >> tau: the random walk it tends to, less its first-order correction (the direct forms
  // lost up to 3 % here to cancellation): (tau0/m) (1/6 + m^2/3 - m^3 a / 4), a = tau0/Tc.
  for (int m : {1, 2, 10, 100}) {
    for (double a : {1e-10, 1e-9}) {  // (m a)^2, the next order, below 1e-14
      const double first_order = s.tau0_s / m * (1.0 / 6 + m * m / 3.0 - m * m * m * a / 4);
      EXPECT_NEAR(GaussMarkovAvar(m * s.tau0_s, s.tau0_s / a, s) / first_order, 1.0, 1e-13)
          << "m " << m << " a " << a;
    }
  }
}

// Richardson-extrapolated central differences in ln p of f (p = T_c or f0): error O(h^4),
// h = 1e-3 / `cycles` (a sinusoid's AVAR turns over ~f0 tau times per unit of ln f0).
template <typename F>
double LogSlope(F f, double p, double cycles = 1) {
  const double h = 1e-3 / std::max(1.0, cycles);
  auto d = [&](double h) { return (f(p * std::exp(h)) - f(p * std::exp(-h))) / (2 * h); };
  return (4 * d(h) - d(2 * h)) / 3;
}

TEST(NoiseModel, TermSlopesMatchDifferencesAcrossForms) {
  ModelGrid s, cont;
  cont.form = TermForm::kContinuous;
  for (const ModelGrid* g : {&s, &cont}) {
    for (double tau : {1.0 / 120, 2.0 / 120, 5.0 / 120, 0.1, 1.0, 30.0, 1000.0}) {
      for (double tc : {1e-3, 0.01, 0.1, 1.0, 10.0, 300.0, 1e5}) {
        const double want = LogSlope([&](double t) { return GaussMarkovAvar(tau, t, *g); }, tc);
        const double got = GaussMarkovAvarDlnTc(tau, tc, *g);
        EXPECT_NEAR(got, want, 1e-8 * std::max(std::abs(want), GaussMarkovAvar(tau, tc, *g)))
            << "GM tau " << tau << " Tc " << tc;
      }
      for (double f0 : {0.013, 0.2, 1.0, 7.3, 29.0}) {
        const double want =
            LogSlope([&](double f) { return SinusoidAvar(tau, f, *g); }, f0, M_PI * f0 * tau);
        const double got = SinusoidAvarDlnF0(tau, f0, *g);
        // Near its zeros (f0 tau whole) the slope is 0 and the differences ~1e-14: against
        // the envelope A^2 / (pi f0 tau)^2 there (the slope itself is ~pi f0 tau of that).
        const double x = M_PI * f0 * tau;
        const double tolerance = 1e-7 * std::max(std::abs(want), SinusoidAvar(tau, f0, *g)) +
                                 1e-9 * std::min(1.0, 1 / (x * x));
        EXPECT_NEAR(got, want, tolerance) << "sinusoid tau " << tau << " f0 " << f0;
      }
    }
  }
}

TEST(NoiseModel, InvalidModelsAreRejected) {
  NoiseModel m = ReferenceModel();
  std::string error;
  EXPECT_TRUE(m.IsValid(&error));
  m.h_0 = -1;
  EXPECT_FALSE(m.IsValid(&error));
  EXPECT_NE(error.find("h_0"), std::string::npos);
  m = ReferenceModel();
  m.gauss_markov[1].tc_s = std::nan("");
  EXPECT_FALSE(m.IsValid(&error));
  EXPECT_NE(error.find("gauss_markov[1]"), std::string::npos);
  std::vector<double> tau = {1.0};
  EXPECT_THROW(TotalAvar(m, tau, ModelGrid{}), SpecError);
}

}  // namespace
}  // namespace mocapnoise
