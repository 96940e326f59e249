// The EWMA charts run in job-id order (ChartsBefore, docs/method.md §13): two workers or a job
// re-queued after a crash store checks out of order (a short recording submitted after a long
// one is checked first), and a check must not continue from whichever check was stored last.
// Synthetic fingerprints over many seeds: log-normal values around a baseline of 10 members.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "mocapnoise/monitor.h"

namespace mocapnoise {
namespace {

constexpr double kSpreadLn = 0.05;  // between-session log-SD of every value

Fingerprint Session(std::mt19937_64& rng, double shift_ln) {
  std::normal_distribution<double> z(0, kSpreadLn);
  Fingerprint f;
  f.values = {{"x oadev@tau0", 0.02 * std::exp(shift_ln + z(rng)), 0, 0.0083},
              {"x oadev@1s", 0.01 * std::exp(shift_ln + z(rng)), 0, 1}};
  return f;
}

Baseline RoomBaseline(std::mt19937_64& rng) {
  std::vector<Fingerprint> members;
  for (int k = 0; k < 10; ++k) members.push_back(Session(rng, 0));
  return BuildBaseline(members, CheckOptions{});
}

double EwmaT(const RoomCheck& c, const std::string& key) {
  for (const CheckedValue& v : c.values) {
    if (v.key == key) return v.ewma_t;
  }
  ADD_FAILURE() << "no " << key;
  return 0;
}

TEST(ChartOrder, ChecksStoredInReverseIdOrderChartAsInOrder) {
  const CheckOptions options;
  for (int seed = 0; seed < 50; ++seed) {
    std::mt19937_64 rng(1300 + seed);
    const Baseline b = RoomBaseline(rng);
    // Jobs 11 and 12 (a shift of 1.5 spreads: no alert, a moving chart), then job 13.
    const Fingerprint s11 = Session(rng, 1.5 * kSpreadLn), s12 = Session(rng, 1.5 * kSpreadLn);
    const Fingerprint s13 = Session(rng, 0);
    const std::vector<EwmaChart> in_order = ChartsBefore(b, {{11, s11}, {12, s12}}, 13, options);
    const std::vector<EwmaChart> reversed = ChartsBefore(b, {{12, s12}, {11, s11}}, 13, options);
    const RoomCheck a = CheckNextSession(b, s13, in_order, options);
    const RoomCheck r = CheckNextSession(b, s13, reversed, options);
    // What CheckSession (the sessions oldest first, by definition) gives.
    const RoomCheck expected = CheckSession(b, {s11, s12, s13}, options);
    for (const char* key : {"x oadev@tau0", "x oadev@1s"}) {
      EXPECT_DOUBLE_EQ(EwmaT(r, key), EwmaT(expected, key)) << "seed " << seed << " " << key;
      EXPECT_DOUBLE_EQ(EwmaT(a, key), EwmaT(expected, key)) << "seed " << seed << " " << key;
    }
    // Job 11's check made after job 12's (stored first): job 11 is the first session after the
    // baseline, its chart starts there, so its EWMA t is its own t (V_1 = lambda^2 (1 + 1/n)).
    const RoomCheck late =
        CheckNextSession(b, s11, ChartsBefore(b, {{12, s12}}, 11, options), options);
    for (const CheckedValue& v : late.values) {
      EXPECT_NEAR(v.ewma_t, v.t, 1e-12 * std::abs(v.t)) << "seed " << seed << " " << v.key;
    }
    // The sessions of job 13 and later, and sessions with no baseline value, move nothing.
    Fingerprint none;
    none.values = {{"y oadev@1s", 0.01, 0, 1}};
    EXPECT_EQ(ChartsBefore(b, {{13, s13}, {14, s11}, {5, none}}, 13, options).size(), 0u);
  }
}

TEST(ChartOrder, AReplayedAlertRestartsTheChart) {
  const CheckOptions options;
  std::mt19937_64 rng(77);
  const Baseline b = RoomBaseline(rng);
  const Fingerprint shifted = Session(rng, 20 * kSpreadLn);  // an alert on its own
  ASSERT_EQ(CheckNextSession(b, shifted, {}, options).verdict, Verdict::kAlert);
  const Fingerprint ok = Session(rng, 0);
  // Stored after job 3's check, job 2's alert still comes before it: the chart restarts.
  const std::vector<EwmaChart> charts = ChartsBefore(b, {{3, ok}, {2, shifted}}, 4, options);
  for (const EwmaChart& c : charts) EXPECT_EQ(c.sessions, 1) << c.key << ": only job 3 counts";
}

}  // namespace
}  // namespace mocapnoise
