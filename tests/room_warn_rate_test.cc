// Issue 13 (outside tester, 5): how often a good session of the members' length is warned. The
// warn level 0.05 (Sidak over the values) holds for each of the three warn tests on its own —
// a session t above warn_t, an EWMA t above warn_t, a session t below -warn_t — so a good
// session warns up to about 3 x 0.05 (less, as t and its EWMA move together). Measured here and
// stated in README "Reading a check": the room of monitor_test simulated by the real pipeline
// (120 Hz, one marker, h_0 and h_-2 x exp(N(0, 0.05^2)) between sessions), per seed a baseline
// of 30 sessions of 120 s and 25 good sessions of 120 s after it, 20 seeds.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/simulate.h"
#include "support/simulated_room.h"

namespace mocapnoise {
namespace {

constexpr double kSessionS = 120;

Fingerprint Session(uint64_t seed, int index) {
  Rng rng(seed * 1000033u + static_cast<uint64_t>(index));
  const NoiseModel m = test::VariedSession(rng);
  return test::SessionFingerprint(m, kSessionS, rng.Next());
}

TEST(RoomCheckWarnRate, GoodSessionsOfTheMembersLengthWarnAsREADMEStates) {
  const CheckOptions options;
  int sessions = 0, alerts = 0, warns = 0, by_ewma = 0, below = 0, above = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    std::vector<Fingerprint> members;
    for (int k = 0; k < 30; ++k) members.push_back(Session(seed, k));
    const Baseline baseline = BuildBaseline(members, options);
    std::vector<EwmaChart> charts;
    for (int k = 30; k < 55; ++k) {
      const RoomCheck c = CheckNextSession(baseline, Session(seed, k), charts, options);
      charts = c.charts;
      ++sessions;
      alerts += c.verdict == Verdict::kAlert;
      if (c.verdict != Verdict::kWarn) continue;
      ++warns;
      // Judge's reason names the deciding statistic first (room_check.cc).
      if (c.reason.find(" is lower than the baseline") != std::string::npos) {
        ++below;
      } else if (c.reason.find("(EWMA t") != std::string::npos) {
        ++by_ewma;
      } else {
        ++above;
      }
    }
  }
  std::printf(
      "%d good %g s sessions: %d false alerts, %d false warnings (%.1f per 100): %d decided by "
      "the EWMA, %d by a session t below, %d by a session t above\n",
      sessions, kSessionS, alerts, warns, 100.0 * warns / sessions, by_ewma, below, above);
  EXPECT_LE(100.0 * alerts / sessions, 1.0);
  // README: about 9 per 100; each of the three tests contributes.
  EXPECT_GE(100.0 * warns / sessions, 5.0);
  EXPECT_LE(100.0 * warns / sessions, 12.0);
  EXPECT_GT(by_ewma, 0);
  EXPECT_GT(below, 0);
  EXPECT_GT(above, 0);
}

}  // namespace
}  // namespace mocapnoise
