// Issue 13, outside tester's finding 3 (docs/method.md §13): good 30 s sessions checked against a
// baseline of 120 s sessions were warned in 4 of 8 — the baseline's spread s holds the
// estimation error of a 120 s session, a 30 s session's ADEV scatters more at every tau (fewer
// averages, a smaller EDF). The check adds the session's own standard error beyond the members'
// to the denominator. Simulated by the real pipeline at 120 Hz, one marker, the room of
// monitor_test (h_0, h_-2 x exp(N(0, 0.05^2)), GM q_c x exp(N(0, 0.025^2)) between sessions):
// per seed a baseline of 30 sessions of 120 s, 25 good sessions of 30 s, then 5 of 30 s with
// white h_0 x 1.2. Over 20 seeds: false alerts <= 1 per 100 and false warnings <= 10 per 100
// good short sessions, the shift alerted within 5 sessions in >= 90 % of the seeds; the same
// sessions judged without their own error (the rule before) warn far more often.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/simulate.h"
#include "support/simulated_room.h"

namespace mocapnoise {
namespace {

constexpr double kMemberS = 120, kShortS = 30;

Fingerprint Session(uint64_t seed, int index, double duration_s, bool shifted) {
  Rng rng(seed * 1000003u + static_cast<uint64_t>(index));
  NoiseModel m = test::VariedSession(rng);
  if (shifted) m.h_0 *= 1.2;
  return test::SessionFingerprint(m, duration_s, rng.Next());
}

struct Rates {
  int seeds = 0, detected = 0, in_control = 0, false_alerts = 0, false_warnings = 0;
  void Print(const char* what) const {
    std::printf(
        "%s: shift alerted within 5 sessions in %d/%d seeds; of %d good sessions %d "
        "false alerts (%.1f per 100), %d false warnings (%.1f per 100)\n",
        what, detected, seeds, in_control, false_alerts, 100.0 * false_alerts / in_control,
        false_warnings, 100.0 * false_warnings / in_control);
  }
};

struct Both {
  Rates own_error, without;  // with the session's own error; the rule before (t = r/sqrt(1+1/n))
};

void Count(const RoomCheck& c, bool shifted, Rates* r, bool* detected) {
  if (!shifted) {
    ++r->in_control;
    r->false_alerts += c.verdict == Verdict::kAlert;
    r->false_warnings += c.verdict == Verdict::kWarn;
  } else if (c.verdict == Verdict::kAlert) {
    *detected = true;
  }
}

Both RunShortSessions(uint64_t first_seed, int seeds) {
  Both out;
  const CheckOptions options;
  for (uint64_t seed = first_seed; seed < first_seed + static_cast<uint64_t>(seeds); ++seed) {
    std::vector<Fingerprint> members;
    for (int k = 0; k < 30; ++k) members.push_back(Session(seed, k, kMemberS, false));
    const Baseline baseline = BuildBaseline(members, options);
    Baseline unaware = baseline;  // within_log_se 0: the session's own error is not added
    for (BaselineValue& v : unaware.values) v.within_log_se = 0;
    std::vector<EwmaChart> charts, charts_unaware;
    bool detected = false, detected_unaware = false;
    for (int k = 30; k < 60; ++k) {
      const bool shifted = k >= 55;
      const Fingerprint f = Session(seed, k, kShortS, shifted);
      const RoomCheck c = CheckNextSession(baseline, f, charts, options);
      const RoomCheck u = CheckNextSession(unaware, f, charts_unaware, options);
      charts = c.charts;
      charts_unaware = u.charts;
      Count(c, shifted, &out.own_error, &detected);
      Count(u, shifted, &out.without, &detected_unaware);
      if (!shifted && c.verdict != Verdict::kOk) {
        std::printf("seed %llu session %d: %s: %s\n", static_cast<unsigned long long>(seed), k,
                    VerdictName(c.verdict), c.reason.c_str());
      }
    }
    out.own_error.detected += detected;
    out.without.detected += detected_unaware;
    ++out.own_error.seeds;
    ++out.without.seeds;
  }
  out.own_error.Print("30 s sessions, the session's own error added");
  out.without.Print("30 s sessions, the rule before (members' spread only)");
  return out;
}

TEST(RoomCheckShortSessions, GoodShortSessionsAreOkAndAShiftIsStillAlerted) {
  const Both r = RunShortSessions(1, 20);
  EXPECT_LE(100.0 * r.own_error.false_alerts / r.own_error.in_control, 1.0);
  EXPECT_LE(100.0 * r.own_error.false_warnings / r.own_error.in_control, 10.0);
  EXPECT_GE(r.own_error.detected, 18);  // >= 90 % of 20 seeds
  // The finding: without the session's own error the short sessions warn far more often.
  EXPECT_GT(r.without.false_warnings + r.without.false_alerts,
            2 * (r.own_error.false_warnings + r.own_error.false_alerts));
}

TEST(RoomCheckShortSessions, TheOwnErrorIsAddedOnlyBeyondTheMembers) {
  // t = (ln v - m) / (s sqrt(1 + q + 1/n)), q = max(0, se^2 - w^2) / s^2 (mocapnoise/monitor.h).
  std::vector<Fingerprint> members;
  for (int k = 0; k < 10; ++k)
    members.push_back({{{"x oadev@1s", std::exp(k % 2 ? 0.1 : -0.1), 0.03}}});
  const Baseline b = BuildBaseline(members, CheckOptions{});
  ASSERT_NEAR(b.values[0].within_log_se, 0.03, 1e-12);
  const double s = b.values[0].sd_log, n = 10, d = 0.3;
  auto t_of = [&](double se) {
    return CheckSession(b, {Fingerprint{{{"x oadev@1s", std::exp(d), se}}}}, CheckOptions{})
        .values[0]
        .t;
  };
  EXPECT_NEAR(t_of(0.03), d / (s * std::sqrt(1 + 1 / n)), 1e-9) << "a member's length: as before";
  EXPECT_NEAR(t_of(0.01), d / (s * std::sqrt(1 + 1 / n)), 1e-9) << "a longer session: as before";
  const double q = (0.2 * 0.2 - 0.03 * 0.03) / (s * s);
  EXPECT_NEAR(t_of(0.2), d / (s * std::sqrt(1 + q + 1 / n)), 1e-9) << "a shorter session";
}

TEST(RoomCheckShortSessions, TheValuesASessionLacksAreNamed) {
  // Finding 5: a short session reaches no 10 s, a job without distance channels has none of
  // the baseline's distance values: each is named in a note, not dropped in silence.
  std::vector<Fingerprint> members(5);
  for (Fingerprint& f : members) {
    for (const char* key : {"x oadev@tau0", "x oadev@10s", "dist(M1, M2) oadev@1s"})
      f.values.push_back({key, 1.0, 0.01});
  }
  const Baseline b = BuildBaseline(members, CheckOptions{});
  const std::vector<std::string> notes =
      NotComparedNotes(b, Fingerprint{{{"x oadev@tau0", 1.0, 0.01}}});
  ASSERT_EQ(notes.size(), 2u);
  EXPECT_EQ(notes[0], "dist(M1, M2): not compared: the job has no dist(M1, M2) channel");
  EXPECT_EQ(notes[1], "x oadev@10s: not compared: the job's curve does not reach 10 s");
  EXPECT_TRUE(NotComparedNotes(b, members[0]).empty());
}

}  // namespace
}  // namespace mocapnoise
