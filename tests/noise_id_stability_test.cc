// The default noise identification is stable across tau (docs/method.md §3, "Which alpha per
// tau"): on PHASE.DAT and every channel of the fixture, for every estimator, the bounds never
// narrow with tau where alpha is unchanged and the EDF never grows x3 from one octave to the
// next; over many seeds of pure power-law noise alpha is constant across tau in most records
// (rates printed beside those of the per-tau identification); a real change of noise type is
// still followed; every tau grid gives the same alpha at the same tau.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/io.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/stability.h"
#include "support/refdata.h"

namespace mocapnoise {
namespace {

const Estimator kAll[] = {Estimator::kAdev, Estimator::kOadev, Estimator::kMdev,  Estimator::kTdev,
                          Estimator::kHdev, Estimator::kOhdev, Estimator::kTotdev};

// Both properties on one octave curve; `what` names it in failures.
void ExpectStableBounds(const std::vector<DeviationPoint>& c, const std::string& what) {
  ASSERT_GE(c.size(), 3u) << what;
  for (size_t i = 1; i < c.size(); ++i) {
    const DeviationPoint &a = c[i - 1], &b = c[i];
    if (!(a.edf > 0) || !(b.edf > 0)) continue;
    EXPECT_LT(b.edf, 3 * a.edf) << what << ": EDF " << a.edf << " at m = " << a.m << " (alpha "
                                << a.alpha << "), " << b.edf << " at m = " << b.m << " (alpha "
                                << b.alpha << ")";
    if (a.alpha == b.alpha) {
      EXPECT_GE(b.hi / b.lo, (a.hi / a.lo) * (1 - 1e-12))
          << what << ": bounds narrow from m = " << a.m << " to " << b.m << " at alpha " << a.alpha;
      EXPECT_LE(b.edf, a.edf * (1 + 1e-12)) << what << " m = " << b.m;
    }
  }
}

TEST(NoiseIdStability, PhaseDatBoundsWidenWithTau) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const std::vector<double> x =
      testing::ReadNumbers(root / "frequency-stability" / "phasedat" / "PHASE.DAT");
  const PhaseData data(x, DataType::kPhase, 1.0);
  NoiseIdCache ids;
  for (Estimator e : kAll) {
    const std::vector<int64_t> m = TauGrid{}.Factors(e, data.phase_points(), 1.0);
    const auto curve = ComputeCurve(data, e, m, CurveOptions{}, &ids);
    ExpectStableBounds(curve, "PHASE.DAT " + std::string(EstimatorName(e)));
    // Stable32 reads white FM at every octave of every estimator; so does the default.
    for (const DeviationPoint& p : curve) EXPECT_EQ(p.alpha, 0) << EstimatorName(e) << p.m;
  }
}

TEST(NoiseIdStability, FixtureBoundsWidenWithTauOnEveryChannel) {
  const Recording rec = ReadRecording("tests/data/static_two_markers.c3d");
  AnalysisSpec spec;
  spec.estimators.assign(std::begin(kAll), std::end(kAll));
  ProgressSink sink;
  const AnalysisResult r = Analyze(rec, spec, sink);
  ASSERT_GE(r.channels.size(), 7u);  // 2 markers x 3 axes + dist
  for (const ChannelResult& ch : r.channels) {
    ASSERT_EQ(ch.curves.size(), std::size(kAll)) << ch.name;
    for (const auto& [e, curve] : ch.curves) {
      ExpectStableBounds(curve, ch.name + " " + std::string(EstimatorName(e)));
    }
  }
}

struct Rates {
  int records = 0, held_constant = 0, per_tau_constant = 0;
};

// Over `seeds` records of n samples of one power law: how often alpha is constant across the
// octave OADEV curve with the default and with the per-tau identification.
Rates ConstantAlphaRates(const NoiseModel& model, int64_t n, int seeds) {
  Rates r;
  const double tau0 = 1.0 / 120;
  for (int s = 0; s < seeds; ++s) {
    const PhaseData data(SimulateSeries(model, n, tau0, 1000 + uint64_t(s)), DataType::kFrequency,
                         tau0, 1);
    const std::vector<int64_t> m = TauGrid{}.Factors(Estimator::kOadev, data.phase_points(), tau0);
    CurveOptions o;
    o.threads = 1;
    NoiseIdCache ids;
    ++r.records;
    for (auto rule : {CurveOptions::NoiseIdRule::kHeld, CurveOptions::NoiseIdRule::kPerTau}) {
      o.noise_id = rule;
      const auto curve = ComputeCurve(data, Estimator::kOadev, m, o, &ids);
      bool constant = true;
      for (const DeviationPoint& p : curve) constant &= p.alpha == curve.front().alpha;
      (rule == CurveOptions::NoiseIdRule::kHeld ? r.held_constant : r.per_tau_constant) += constant;
      if (rule == CurveOptions::NoiseIdRule::kHeld) {
        ExpectStableBounds(curve, "seed " + std::to_string(s) + " n " + std::to_string(n));
      }
    }
  }
  return r;
}

TEST(NoiseIdStability, PurePowerLawsKeepOneAlphaInMostSeeds) {
  struct Kind {
    const char* name;
    NoiseModel model;
    double min_rate;  // of records with one alpha at every octave (default rule)
  };
  NoiseModel white, flicker, walk;
  white.h_0 = 1;
  flicker.h_m1 = 1;
  walk.h_m2 = 1;
  // Measured over these seeds: white 100 %, flicker FM 85-95 %, random walk 100 %; the
  // per-tau identification 5-23 %, 0-3 % and 30-48 %.
  const Kind kinds[] = {
      {"white FM", white, 0.95}, {"flicker FM", flicker, 0.8}, {"random-walk FM", walk, 0.95}};
  constexpr int kSeeds = 60;
  for (const Kind& k : kinds) {
    for (int64_t n : {1001, 5000, 36000}) {
      const Rates r = ConstantAlphaRates(k.model, n, kSeeds);
      std::printf(
          "%-15s N = %5lld: alpha constant across tau in %3d %% of %d records "
          "(default), %3d %% (per tau)\n",
          k.name, static_cast<long long>(n), 100 * r.held_constant / r.records, r.records,
          100 * r.per_tau_constant / r.records);
      EXPECT_GE(r.held_constant, k.min_rate * r.records) << k.name << " N = " << n;
      EXPECT_GT(r.held_constant, r.per_tau_constant) << k.name << " N = " << n;
    }
  }
}

// White FM whose random walk takes over at long tau: the default still follows the change to
// random-walk FM (the evidence there is many standard errors).
TEST(NoiseIdStability, ARealChangeIsFollowed) {
  NoiseModel m;
  m.h_0 = 1;
  m.h_m2 = 0.05;  // AVAR crossover at tau ~ sqrt(3 h0 / (2 pi^2 h_m2)) ~ 1.2 s
  const double tau0 = 1.0 / 120;
  int followed = 0;
  constexpr int kSeeds = 20;
  for (int s = 0; s < kSeeds; ++s) {
    const PhaseData data(SimulateSeries(m, 36000, tau0, 77 + uint64_t(s)), DataType::kFrequency,
                         tau0, 1);
    const std::vector<int64_t> f = TauGrid{}.Factors(Estimator::kOadev, data.phase_points(), tau0);
    const auto curve = ComputeCurve(data, Estimator::kOadev, f, CurveOptions{});
    ASSERT_FALSE(curve.empty());
    EXPECT_EQ(curve.front().alpha, 0) << "seed " << s;
    followed += curve.back().alpha == -2;
  }
  EXPECT_GE(followed, kSeeds - 1);
}

// The default alpha at a factor is that of the nearest octave, whatever the grid.
TEST(NoiseIdStability, EveryGridGivesTheSameAlphaAtTheSameTau) {
  NoiseModel m;
  m.h_0 = 1;
  m.h_m1 = 0.02;
  m.h_m2 = 0.01;
  const double tau0 = 1.0 / 120;
  const PhaseData data(SimulateSeries(m, 20000, tau0, 5), DataType::kFrequency, tau0, 1);
  const TauGrid all = *TauGrid::Parse("all", nullptr);
  const auto octave = ComputeCurve(
      data, Estimator::kOadev, TauGrid{}.Factors(Estimator::kOadev, data.phase_points(), tau0), {});
  const auto dense = ComputeCurve(data, Estimator::kOadev,
                                  all.Factors(Estimator::kOadev, data.phase_points(), tau0), {});
  ASSERT_GT(dense.size(), 3 * octave.size());
  for (const DeviationPoint& p : dense) {
    const int k = int(std::lround(std::log2(double(p.m))));
    for (const DeviationPoint& o : octave) {
      if (o.m == (int64_t(1) << k)) {
        EXPECT_EQ(p.alpha, o.alpha) << "m = " << p.m;
      }
    }
  }
}

}  // namespace
}  // namespace mocapnoise
