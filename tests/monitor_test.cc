// Issue 13 acceptance 1 (the room check, docs/method.md §13), on simulated sessions analysed
// by the real pipeline (2^14 samples at 120 Hz, one marker): a baseline of 30 in-control
// sessions, 25 more in control, then 5 after a shift (white h_0 x 1.2, or an added
// Gauss-Markov term). The stated spread between sessions: h_0 and h_-2 x exp(N(0, 0.05^2)),
// each GM q_c x exp(N(0, 0.025^2)) (5 % in the variances). Over 20 seeds a scenario: the alert
// fires within 5 sessions of the shift in >= 90 % and in-control sessions give <= 1 false
// alert per 100. Also the t distribution against tabulated values and the verdict's
// invariants. The check's power is set by the shift in units of the between-session spread
// (docs/method.md §13): h_0 x 1.2 with a 10 % spread and a 10-session baseline is found within 5
// sessions in 2 of 20 seeds.

#include "mocapnoise/monitor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/simulate.h"
#include "support/simulated_room.h"

namespace mocapnoise {
namespace {

TEST(StudentT, MatchesTabulatedQuantiles) {
  // Upper quantiles (any statistics table, e.g. NIST/SEMATECH e-Handbook §1.3.6.7.2).
  EXPECT_NEAR(StudentTUpperQuantile(0.05, 1), 6.314, 1e-3);
  EXPECT_NEAR(StudentTUpperQuantile(0.025, 9), 2.262, 1e-3);
  EXPECT_NEAR(StudentTUpperQuantile(0.005, 9), 3.250, 1e-3);
  EXPECT_NEAR(StudentTUpperQuantile(0.001, 29), 3.396, 1e-3);
  EXPECT_NEAR(StudentTUpperQuantile(0.05, 1e6), 1.645, 1e-3);
  EXPECT_NEAR(StudentTUpperQuantile(0.95, 9), -1.833, 1e-3);
  for (double dof : {2.0, 5.0, 30.0}) {
    for (double p : {1e-6, 0.01, 0.3}) {
      EXPECT_NEAR(StudentTUpperTail(StudentTUpperQuantile(p, dof), dof), p, p * 1e-9);
    }
  }
}

using test::RoomModel;

enum class Shift { kNone, kWhite, kAddedGaussMarkov };
// Raises the nominal ADEV by at most 20 % at any octave tau (AddedTermRaisesAdevBy20PercentAtMost).
constexpr GaussMarkovTerm kAddedTerm{7.5e-3, 0.5};

TEST(RoomCheck, AddedTermRaisesAdevBy20PercentAtMost) {
  NoiseModel shifted = RoomModel();
  shifted.gauss_markov.push_back(kAddedTerm);
  std::vector<double> taus;
  for (double tau = 1 / 120.0; tau < 100; tau *= 2) taus.push_back(tau);
  const ModelGrid grid;
  const std::vector<double> base = TotalAvar(RoomModel(), taus, grid);
  const std::vector<double> more = TotalAvar(shifted, taus, grid);
  double largest = 0;
  for (size_t k = 0; k < taus.size(); ++k)
    largest = std::max(largest, std::sqrt(more[k] / base[k]));
  std::printf("the added term raises ADEV by x%.3f at most\n", largest);
  EXPECT_LE(largest, 1.2);
  EXPECT_GE(largest, 1.05);
}

Fingerprint Session(uint64_t seed, int index, Shift shift) {
  Rng rng(seed * 1000003u + static_cast<uint64_t>(index));
  NoiseModel m = test::VariedSession(rng);
  if (shift == Shift::kWhite) m.h_0 *= 1.2;
  if (shift == Shift::kAddedGaussMarkov) m.gauss_markov.push_back(kAddedTerm);
  return test::SessionFingerprint(m, 16384 / SimulationOptions{}.rate_hz, rng.Next());
}

struct Rates {
  int detected = 0, seeds = 0, false_alerts = 0, in_control = 0, warnings = 0;
};

Rates RunScenario(Shift shift, uint64_t first_seed, int seeds) {
  Rates rates;
  const CheckOptions options;
  for (uint64_t seed = first_seed; seed < first_seed + static_cast<uint64_t>(seeds); ++seed) {
    std::vector<Fingerprint> reference;
    for (int k = 0; k < 30; ++k) reference.push_back(Session(seed, k, Shift::kNone));
    const Baseline baseline = BuildBaseline(reference, options);
    std::vector<Fingerprint> checked;
    bool detected = false;
    for (int k = 30; k < 60; ++k) {
      checked.push_back(Session(seed, k, k < 55 ? Shift::kNone : shift));
      const RoomCheck c = CheckSession(baseline, checked, options);
      if (k < 55) {
        ++rates.in_control;
        rates.false_alerts += c.verdict == Verdict::kAlert;
        rates.warnings += c.verdict == Verdict::kWarn;
        if (c.verdict == Verdict::kAlert)
          std::printf("seed %llu session %d: false alert: %s\n",
                      static_cast<unsigned long long>(seed), k, c.reason.c_str());
      } else if (c.verdict == Verdict::kAlert && !detected) {
        detected = true;
        std::printf("seed %llu: alert %d session(s) after the shift: %s\n",
                    static_cast<unsigned long long>(seed), k - 54, c.reason.c_str());
      }
    }
    rates.detected += detected;
    ++rates.seeds;
  }
  std::printf("detected in %d/%d seeds, false alerts %d in %d in-control sessions, warnings %d\n",
              rates.detected, rates.seeds, rates.false_alerts, rates.in_control, rates.warnings);
  return rates;
}

TEST(RoomCheck, WhiteNoiseTimes1Point2IsAlertedWithin5SessionsWithFewFalseAlerts) {
  const Rates r = RunScenario(Shift::kWhite, 1, 20);
  EXPECT_GE(r.detected, 18);                              // >= 90 %
  EXPECT_LE(100.0 * r.false_alerts / r.in_control, 1.0);  // <= 1 per 100
}

TEST(RoomCheck, AnAddedGaussMarkovTermIsAlertedWithin5SessionsWithFewFalseAlerts) {
  const Rates r = RunScenario(Shift::kAddedGaussMarkov, 101, 20);
  EXPECT_GE(r.detected, 18);
  EXPECT_LE(100.0 * r.false_alerts / r.in_control, 1.0);
}

TEST(RoomCheck, VerdictsAndTheirReasons) {
  const CheckOptions options;
  std::vector<Fingerprint> reference;
  for (int k = 0; k < 10; ++k) {
    // ln value = 0 +- 0.1 alternating: mean 1 mm, SD about 0.105.
    reference.push_back({{{"x adev@1s", std::exp(k % 2 ? 0.1 : -0.1), 0.01}}});
  }
  const Baseline b = BuildBaseline(reference, options);
  ASSERT_EQ(b.values.size(), 1u);
  EXPECT_NEAR(b.values[0].mean_log, 0, 1e-12);
  auto check = [&](double value) {
    return CheckSession(b, {Fingerprint{{{"x adev@1s", value, 0.01}}}}, options);
  };
  EXPECT_EQ(check(1.0).verdict, Verdict::kOk);
  const RoomCheck high = check(std::exp(1.0));  // ~9.5 SD up
  EXPECT_EQ(high.verdict, Verdict::kAlert);
  EXPECT_NE(high.reason.find("x adev@1s grew"), std::string::npos) << high.reason;
  const RoomCheck low = check(std::exp(-1.0));  // noise much lower: a warning, never an alert
  EXPECT_EQ(low.verdict, Verdict::kWarn);
  EXPECT_NE(low.reason.find("lower than the baseline"), std::string::npos) << low.reason;
  // Scaling every value by k moves nothing: the check is on ln value against ln baseline.
  std::vector<Fingerprint> scaled = reference;
  for (Fingerprint& f : scaled) f.values[0].value *= 7;
  const Baseline bs = BuildBaseline(scaled, options);
  const RoomCheck hs =
      CheckSession(bs, {Fingerprint{{{"x adev@1s", 7 * std::exp(1.0), 0.01}}}}, options);
  EXPECT_NEAR(hs.values[0].t, high.values[0].t, 1e-9);
  // Too few sessions, and nothing in common, are errors that say so.
  reference.resize(4);
  EXPECT_THROW(BuildBaseline(reference, options), SpecError);
  EXPECT_THROW(CheckSession(b, {Fingerprint{{{"y adev@1s", 1.0, 0.01}}}}, options), SpecError);
}

// A baseline of `members` sessions with the given keys, ln value ~ N(0, 0.1^2) each.
Baseline RandomBaseline(Rng& rng, const std::vector<std::string>& keys, int members) {
  std::vector<Fingerprint> reference(static_cast<size_t>(members));
  for (Fingerprint& f : reference) {
    for (const std::string& key : keys)
      f.values.push_back({key, std::exp(0.1 * rng.Normal()), 0.01});
  }
  return BuildBaseline(reference, CheckOptions{});
}

Fingerprint InControl(Rng& rng, const std::vector<std::string>& keys) {
  Fingerprint f;
  for (const std::string& key : keys) f.values.push_back({key, std::exp(0.1 * rng.Normal()), 0.01});
  return f;
}

TEST(RoomCheck, TheEwmaRestartsAfterAnAlertedSession) {
  // Control-chart practice: after an alert the chart runs over the sessions since it, so the
  // check of any session after an alert is the check of the sessions since the alert alone.
  const CheckOptions options;
  const std::vector<std::string> keys = {"x adev@tau0", "x adev@1s", "y adev@10s"};
  int ok_after_fix = 0, seeds = 0;
  for (uint64_t seed = 1; seed <= 50; ++seed, ++seeds) {
    Rng rng(seed);
    const Baseline b = RandomBaseline(rng, keys, 10);
    std::vector<Fingerprint> sessions;
    for (int k = 0; k < 3; ++k) sessions.push_back(InControl(rng, keys));
    Fingerprint bad = InControl(rng, keys);
    bad.values[1].value *= std::exp(2.0);  // ~20 SD up: an alert on its own
    sessions.push_back(bad);
    ASSERT_EQ(CheckSession(b, sessions, options).verdict, Verdict::kAlert);
    std::vector<Fingerprint> since;
    for (int k = 0; k < 6; ++k) {
      sessions.push_back(InControl(rng, keys));
      since.push_back(sessions.back());
      const RoomCheck all = CheckSession(b, sessions, options);
      const RoomCheck alone = CheckSession(b, since, options);
      ASSERT_EQ(all.values.size(), alone.values.size());
      for (size_t v = 0; v < all.values.size(); ++v) {
        EXPECT_NEAR(all.values[v].ewma_t, alone.values[v].ewma_t, 1e-12) << seed << " " << k;
      }
      EXPECT_EQ(all.verdict, alone.verdict);
      if (k == 0) ok_after_fix += all.verdict != Verdict::kAlert;
    }
  }
  // The first good session after the alert: only its own t could alert (alpha 0.002).
  EXPECT_GE(ok_after_fix, seeds - 1);
}

TEST(RoomCheck, TheReasonNamesTheValueFurthestOverItsCriticalValue) {
  const CheckOptions options;
  const std::vector<std::string> keys = {"x adev@10s", "y adev@tau0", "z adev@1s"};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed);
    const Baseline b = RandomBaseline(rng, keys, 10);
    // An alert: x adev@10s far up on its own; y a little up, every session: its EWMA grows.
    std::vector<Fingerprint> sessions;
    for (int k = 0; k < 8; ++k) {
      sessions.push_back(InControl(rng, keys));
      sessions.back().values[1].value *= std::exp(0.1);
    }
    sessions.back().values[0].value *= 6.5;
    const RoomCheck alert = CheckSession(b, sessions, options);
    ASSERT_EQ(alert.verdict, Verdict::kAlert) << alert.reason;
    const CheckedValue* furthest = &alert.values[0];
    for (const CheckedValue& v : alert.values) {
      if (std::max(v.t, v.ewma_t) > std::max(furthest->t, furthest->ewma_t)) furthest = &v;
    }
    EXPECT_EQ(alert.reason.rfind(furthest->key + " grew: x", 0), 0u) << alert.reason;
    char t[32];
    std::snprintf(t, sizeof t, "session t %.1f", furthest->t);
    EXPECT_NE(alert.reason.find(t), std::string::npos) << alert.reason;
    // A warning: z clearly lower (|t| larger) than x a little over warn_t.
    Fingerprint warn = InControl(rng, keys);
    const BaselineValue& bx = b.values[0];
    const BaselineValue& bz = b.values[2];
    const double scale = std::sqrt(1 + 1 / 10.0);
    warn.values[0].value = std::exp(bx.mean_log + 3.0 * scale * bx.sd_log);
    warn.values[1].value = std::exp(b.values[1].mean_log);
    warn.values[2].value = std::exp(bz.mean_log - 3.6 * scale * bz.sd_log);
    const RoomCheck w = CheckSession(b, {warn}, options);
    ASSERT_EQ(w.verdict, Verdict::kWarn) << w.reason << " warn_t " << w.warn_t;
    EXPECT_EQ(w.reason.rfind("z adev@1s is lower than the baseline: x", 0), 0u) << w.reason;
    EXPECT_NE(w.reason.find("session t -3.6"), std::string::npos) << w.reason;
    EXPECT_EQ(w.reason.find("0000"), std::string::npos) << w.reason;  // not to_string's digits
  }
}

// The server checks a job from the charts the room's previous check stored (O(1) reads): over
// 40 sessions with drifts, alerts (the chart restarts) and sessions lacking a value, every
// chained check equals the EWMA written out as its sum, e_j = sum_i lambda (1 - lambda)^(j-i)
// r_i over the sessions since the last alert (NIST/SEMATECH e-Handbook §6.3.2.4).
TEST(RoomCheck, ChainedChecksEqualTheEwmaOverTheWholeHistory) {
  const CheckOptions options;
  const std::vector<std::string> keys = {"x oadev@tau0", "x oadev@1s", "y oadev@10s"};
  int alerts = 0, followed = 0, after_alert = 0;  // followed: alerts with a session after them
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed);
    const Baseline b = RandomBaseline(rng, keys, 10);
    const double n = b.members;
    std::vector<Fingerprint> sessions;
    std::vector<EwmaChart> charts;                    // what the store keeps between checks
    std::vector<std::vector<double>> r(keys.size());  // r_i since the last alert, per key
    for (int s = 0; s < 40; ++s) {
      Fingerprint f = InControl(rng, keys);
      if (s >= 12 && s < 22) f.values[1].value *= std::exp(0.12 * (s - 11));  // a slow drift
      if (s == 30) f.values[0].value *= std::exp(1.5);                        // one bad session
      if (s % 7 == 3) f.values.erase(f.values.begin() + 2);  // a session without y oadev@10s
      sessions.push_back(f);
      const RoomCheck chained = CheckNextSession(b, f, charts, options);
      const RoomCheck replayed = CheckSession(b, sessions, options);
      ASSERT_EQ(chained.values.size(), f.values.size());
      ASSERT_EQ(replayed.values.size(), f.values.size());
      for (size_t v = 0; v < chained.values.size(); ++v) {
        const CheckedValue& c = chained.values[v];
        // The baseline keeps its keys sorted, the session in `keys`' order: look both up.
        const size_t k = static_cast<size_t>(
            std::find_if(b.values.begin(), b.values.end(),
                         [&](const BaselineValue& x) { return x.key == c.key; }) -
            b.values.begin());
        ASSERT_LT(k, b.values.size());
        const BaselineValue& bv = b.values[k];
        const auto fv = std::find_if(f.values.begin(), f.values.end(),
                                     [&](const FingerprintValue& x) { return x.key == c.key; });
        ASSERT_NE(fv, f.values.end());
        r[k].push_back((std::log(fv->value) - bv.mean_log) / bv.sd_log);
        const size_t j = r[k].size();
        double e = 0;
        for (size_t i = 0; i < j; ++i) {
          e += options.lambda * std::pow(1 - options.lambda, static_cast<double>(j - 1 - i)) *
               r[k][i];
        }
        const double d = std::pow(1 - options.lambda, static_cast<double>(j));
        const double var =
            options.lambda / (2 - options.lambda) * (1 - d * d) + (1 - d) * (1 - d) / n;
        EXPECT_NEAR(c.ewma_t, e / std::sqrt(var), 1e-9) << seed << " session " << s << " " << c.key;
        EXPECT_NEAR(c.t, r[k].back() / std::sqrt(1 + 1 / n), 1e-12);
        EXPECT_EQ(c.ewma_t, replayed.values[v].ewma_t);
        EXPECT_EQ(c.t > chained.alert_t, c.value > c.band_high) << c.t << " " << chained.alert_t;
        EXPECT_NEAR(std::log(c.band_high / c.baseline_geomean),
                    -std::log(c.band_low / c.baseline_geomean), 1e-12);
      }
      EXPECT_EQ(chained.verdict, replayed.verdict);
      after_alert += !charts.empty() && charts[0].sessions == 0 && charts[1].sessions == 0;
      if (chained.verdict == Verdict::kAlert) {
        ++alerts;
        followed += s + 1 < 40;
        for (auto& rk : r) rk.clear();  // the restart the chained charts must show
        for (const EwmaChart& c : chained.charts) EXPECT_EQ(c.sessions, 0);
      }
      charts = chained.charts;
    }
  }
  std::printf("%d alerts in 20 x 40 sessions, %d checks right after one\n", alerts, after_alert);
  EXPECT_GE(alerts, 20);  // the sequence exercises the restart
  EXPECT_EQ(after_alert, followed) << "the check after an alert starts from restarted charts";
}

// Issue 13 finding C: sessions of a room with two markers; per channel ln ADEV = the marker's
// own level + the session's room level + the channel's own scatter (estimation noise and what
// moves one marker), so a geometric mean over m channels varies as s_room^2 + s_channel^2 / m
// and its mean depends on which markers. A job of one marker (--channels M1) against the
// two-marker baseline: compared as it is, its t spreads wider and sits off 0; matched
// (MatchChannels), it is compared with the members' own values over M1.
constexpr double kRoomSpread = 0.05, kChannelSpread = 0.08;

std::vector<ChannelValue> TwoMarkerSession(Rng& rng, bool only_m1) {
  std::vector<ChannelValue> out;
  for (const char* axis : {"x", "y", "z"}) {
    for (const char* tau : {"tau0", "1s", "10s"}) {
      const std::string key = std::string(axis) + " oadev@" + tau;
      const double room = kRoomSpread * rng.Normal();
      for (int marker = 1; marker <= 2; ++marker) {
        const double own = marker == 1 ? 0.05 : -0.05;  // M1 a little noisier than M2
        const double ln_value = -3.9 + own + room + kChannelSpread * rng.Normal();
        if (marker == 1 || !only_m1) {
          out.push_back({"M" + std::to_string(marker) + "." + axis, key, std::exp(ln_value), 0.01});
        }
      }
    }
  }
  return out;
}

struct SubsetRates {
  int sessions = 0, false_alerts = 0;
  double sum_t = 0, sum_t2 = 0;
  void Add(const RoomCheck& c) {
    ++sessions;
    false_alerts += c.verdict == Verdict::kAlert;
    for (const CheckedValue& v : c.values) sum_t += v.t, sum_t2 += v.t * v.t;
  }
  double MeanT(size_t keys) const { return sum_t / static_cast<double>(sessions * keys); }
  double SdT(size_t keys) const {
    const double m = MeanT(keys);
    return std::sqrt(sum_t2 / static_cast<double>(sessions * keys) - m * m);
  }
};

TEST(RoomCheck, AJobOfFewerChannelsIsComparedOverTheSameChannels) {
  const CheckOptions options;
  SubsetRates as_is, matched, full;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed * 7919);
    std::vector<std::vector<ChannelValue>> members;
    for (int k = 0; k < 30; ++k) members.push_back(TwoMarkerSession(rng, false));
    std::vector<Fingerprint> fingerprints;
    for (const auto& m : SharedChannelValues(members, nullptr))
      fingerprints.push_back(CombineChannels(m));
    const Baseline b = BuildBaseline(fingerprints, options);
    std::vector<Fingerprint> naive_sessions, matched_sessions, full_sessions;
    for (int k = 0; k < 25; ++k) {
      const std::vector<ChannelValue> one = TwoMarkerSession(rng, true);
      naive_sessions.push_back(CombineChannels(one));
      as_is.Add(CheckSession(b, naive_sessions, options));
      const ChannelMatch match = MatchChannels(b, members, one, options);
      ASSERT_EQ(match.notes.size(), 3u) << "x, y, z each compared over M1";
      matched_sessions.push_back(match.on_scale);
      RoomCheck c = CheckSession(b, matched_sessions, options);
      ShowMatchedValues(match, &c);
      matched.Add(c);
      // The value shown is the job's own geometric mean over M1.
      for (const CheckedValue& v : c.values) {
        for (const FingerprintValue& f : naive_sessions.back().values) {
          if (f.key == v.key) {
            EXPECT_NEAR(v.value, f.value, 1e-12 * f.value);
          }
        }
      }
      // A job with both markers is compared with the stored values, unchanged.
      const std::vector<ChannelValue> two = TwoMarkerSession(rng, false);
      const ChannelMatch same = MatchChannels(b, members, two, options);
      EXPECT_TRUE(same.notes.empty());
      full_sessions.push_back(CombineChannels(two));
      const RoomCheck direct = CheckSession(b, full_sessions, options);
      full.Add(direct);
      std::vector<Fingerprint> via = full_sessions;
      via.back() = same.on_scale;
      const RoomCheck through = CheckSession(b, via, options);
      ASSERT_EQ(direct.values.size(), through.values.size());
      for (size_t v = 0; v < direct.values.size(); ++v)
        EXPECT_NEAR(direct.values[v].t, through.values[v].t, 1e-9);
    }
  }
  const size_t keys = 9;
  std::printf("one-marker jobs compared as they are: t mean %.2f SD %.2f, %d false alerts in %d\n",
              as_is.MeanT(keys), as_is.SdT(keys), as_is.false_alerts, as_is.sessions);
  std::printf("one-marker jobs matched: t mean %.2f SD %.2f, %d false alerts in %d\n",
              matched.MeanT(keys), matched.SdT(keys), matched.false_alerts, matched.sessions);
  std::printf("two-marker jobs: t mean %.2f SD %.2f, %d false alerts in %d\n", full.MeanT(keys),
              full.SdT(keys), full.false_alerts, full.sessions);
  // The finding: compared as they are, one-marker jobs are over-alarmed.
  EXPECT_GT(100.0 * as_is.false_alerts / as_is.sessions, 1.0);
  EXPECT_GT(as_is.SdT(keys), 1.15);
  // Matched, they behave as the full jobs: t about N(0, 1), <= 1 false alert per 100.
  EXPECT_LE(100.0 * matched.false_alerts / matched.sessions, 1.0);
  EXPECT_LE(100.0 * full.false_alerts / full.sessions, 1.0);
  EXPECT_NEAR(matched.MeanT(keys), 0, 0.15);
  EXPECT_NEAR(matched.SdT(keys), 1, 0.12);
  EXPECT_NEAR(full.SdT(keys), 1, 0.12);
}

TEST(RoomCheck, ChannelsTheMembersDoNotShareAreNamed) {
  Rng rng(5);
  std::vector<std::vector<ChannelValue>> members;
  for (int k = 0; k < 8; ++k) members.push_back(TwoMarkerSession(rng, k == 3));
  std::vector<std::string> notes;
  const auto shared = SharedChannelValues(members, &notes);
  ASSERT_EQ(notes.size(), 3u);
  EXPECT_EQ(notes[0].rfind("M2.x: 7 of 8 members have it", 0), 0u) << notes[0];
  for (const auto& m : shared) {
    for (const ChannelValue& v : m) EXPECT_EQ(v.channel.rfind("M1.", 0), 0u) << v.channel;
  }
  // A job with none of the members' channels cannot be compared, and says why.
  std::vector<Fingerprint> f;
  for (const auto& m : shared) f.push_back(CombineChannels(m));
  const Baseline b = BuildBaseline(f, CheckOptions{});
  std::vector<ChannelValue> other = TwoMarkerSession(rng, false);
  for (ChannelValue& v : other) v.channel = "Q" + v.channel;
  try {
    MatchChannels(b, members, other, CheckOptions{});
    ADD_FAILURE() << "no channel in common";
  } catch (const SpecError& e) {
    EXPECT_NE(std::string(e.what()).find("none of the members' x channels (M1.x)"),
              std::string::npos)
        << e.what();
  }
}

// Issue 13 finding A: a repeat (the same recording analysed again) is reported with its own t
// and the EWMA as it stood, and leaves the chart as it was.
TEST(RoomCheck, ARepeatDoesNotAdvanceTheEwma) {
  const CheckOptions options;
  const std::vector<std::string> keys = {"x oadev@tau0", "x oadev@1s", "y oadev@10s"};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed + 500);
    const Baseline b = RandomBaseline(rng, keys, 10);
    std::vector<Fingerprint> sessions;
    for (int k = 0; k < 4; ++k) sessions.push_back(InControl(rng, keys));
    const Fingerprint& again = sessions.back();
    const RoomCheck as_last = CheckSession(b, sessions, options);
    const RoomCheck repeat = CheckRepeat(b, sessions, again, options);
    ASSERT_EQ(repeat.values.size(), as_last.values.size());
    for (size_t v = 0; v < repeat.values.size(); ++v) {
      EXPECT_NEAR(repeat.values[v].t, as_last.values[v].t, 1e-12);
      // After an alerted session the chart restarts: the EWMA stands at 0.
      const double stood = as_last.verdict == Verdict::kAlert ? 0 : as_last.values[v].ewma_t;
      EXPECT_NEAR(repeat.values[v].ewma_t, stood, 1e-12);
    }
    // Counted again, the same recording would move the EWMA; as a repeat it moves nothing: the
    // next new session's check is that of the sessions without the repeat.
    std::vector<Fingerprint> twice = sessions;
    twice.push_back(again);
    twice.push_back(InControl(rng, keys));
    std::vector<Fingerprint> once = sessions;
    once.push_back(twice.back());
    const RoomCheck counted = CheckSession(b, twice, options);
    const RoomCheck not_counted = CheckSession(b, once, options);
    bool differs = false;
    for (size_t v = 0; v < counted.values.size(); ++v)
      differs |= std::abs(counted.values[v].ewma_t - not_counted.values[v].ewma_t) > 1e-6;
    EXPECT_TRUE(differs);
    // With no counted session (a repeat of a member) the EWMA is 0.
    for (const CheckedValue& v : CheckRepeat(b, {}, again, options).values) EXPECT_EQ(v.ewma_t, 0);
  }
}

// The server's repeat: from the charts the previous check stored, a repeat's reply carries those
// charts unchanged (the next new session continues from them), its ewma_t is where the charts
// stand, and the chain with repeats between its sessions equals the check of the new sessions
// alone, over drifts and alerts (the restart) in 20 x 30 sessions.
TEST(RoomCheck, ARepeatCopiesThePreviousChartsUnchanged) {
  const CheckOptions options;
  const std::vector<std::string> keys = {"x oadev@tau0", "x oadev@1s", "y oadev@10s"};
  int repeats = 0, after_alert = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed + 900);
    const Baseline b = RandomBaseline(rng, keys, 8);
    std::vector<Fingerprint> sessions;  // the new ones only
    std::vector<EwmaChart> charts;
    RoomCheck last;
    for (int s = 0; s < 30; ++s) {
      Fingerprint f = InControl(rng, keys);
      if (s >= 10 && s < 18) f.values[1].value *= std::exp(0.15 * (s - 9));  // a drift
      sessions.push_back(f);
      const RoomCheck chained = CheckNextSession(b, f, charts, options);
      const RoomCheck replayed = CheckSession(b, sessions, options);
      ASSERT_EQ(chained.values.size(), replayed.values.size());
      for (size_t v = 0; v < chained.values.size(); ++v) {
        EXPECT_NEAR(chained.values[v].ewma_t, replayed.values[v].ewma_t, 1e-9) << seed << " " << s;
      }
      charts = chained.charts;
      last = chained;
      // Repeats of this session or of an earlier one, 0 to 2 of them.
      const int n_repeats = static_cast<int>(rng.Uniform() * 3);
      for (int k = 0; k < n_repeats; ++k, ++repeats) {
        const Fingerprint& again =
            sessions[static_cast<size_t>(rng.Uniform() * static_cast<double>(sessions.size()))];
        const RoomCheck repeat = CheckRepeat(b, again, charts, options);
        ASSERT_EQ(repeat.charts.size(), charts.size());
        for (size_t c = 0; c < charts.size(); ++c) {
          EXPECT_EQ(repeat.charts[c].key, charts[c].key);
          EXPECT_EQ(repeat.charts[c].ewma, charts[c].ewma);
          EXPECT_EQ(repeat.charts[c].sessions, charts[c].sessions);
        }
        ASSERT_EQ(repeat.values.size(), last.values.size());
        for (size_t v = 0; v < repeat.values.size(); ++v) {
          const double stood = last.verdict == Verdict::kAlert ? 0 : last.values[v].ewma_t;
          EXPECT_NEAR(repeat.values[v].ewma_t, stood, 1e-9);
          const CheckedValue& r = repeat.values[v];
          EXPECT_EQ(r.t > repeat.alert_t, r.value > r.band_high) << r.t << " " << repeat.alert_t;
        }
        after_alert += last.verdict == Verdict::kAlert;
        charts = repeat.charts;  // what the store keeps: the next check reads the repeat's
      }
    }
  }
  std::printf("%d repeats, %d of them right after an alert\n", repeats, after_alert);
  EXPECT_GE(repeats, 400);
  EXPECT_GE(after_alert, 1);
}

}  // namespace
}  // namespace mocapnoise
