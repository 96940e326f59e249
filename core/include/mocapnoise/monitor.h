#pragma once
// Watching a room over time (docs/method.md §13): a session's fingerprint (ADEV at fixed tau
// per channel kind), a baseline made from reference sessions of the room, and the check of a
// later session against it with a verdict ok | warn | alert.
//
// The rule, for every fingerprint value k of the baseline (n members, mean m_k and SD s_k of
// ln value across the members, so the spread between sessions is measured, not assumed):
//   q_k = max(0, se_k^2 - w_k^2) / s_k^2        the session's own estimation error beyond the
//                                               members' (se_k its log_se from the curve's EDF,
//                                               w_k the members' RMS log_se): s_k holds the
//                                               error of a member's length, a shorter session
//                                               scatters more
//   r_k = (ln v_k - m_k) / (s_k sqrt(1 + q_k))  standardised deviation of this session
//   t_k = (ln v_k - m_k) / (s_k sqrt(1 + q_k + 1/n))  ~ Student t, n - 1 dof, when in control
//   EWMA over the sessions checked since the baseline, e_j = lambda r_j + (1 - lambda) e_{j-1},
//   e_0 = 0, with in-control variance V_j = lambda/(2 - lambda) (1 - (1 - lambda)^{2j}) +
//   (1 - (1 - lambda)^j)^2 / n (the baseline's own error is shared by every session), so
//   u_k = e_j / sqrt(V_j) ~ t_{n-1} (NIST/SEMATECH e-Handbook §6.3.2.4, EWMA control charts).
// Alert: some t_k or u_k above the one-sided t critical value for alert_alpha (Sidak over the
// K values, for each of the two statistics): the noise grew. Warn: the same at warn_alpha, or
// some t_k below minus that value (noise clearly lower than the baseline: another setup or
// filtering?). A session's false-alert chance is at most about 2 alert_alpha.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/stability.h"
#include "mocapnoise/study.h"

namespace mocapnoise {

struct FingerprintValue {
  std::string key;    // "x oadev@1s": channel kind, estimator, nominal tau
  double value = 0;   // > 0, in the channel's unit (mm)
  double log_se = 0;  // within-session standard error of ln(value), from the curve's EDF
  double tau_s = 0;   // the curve's tau the value is at (geometric mean over the kind's channels)
};

struct Fingerprint {
  std::vector<FingerprintValue> values;
};

// Nominal taus of a fingerprint: tau0 (the sample interval), 1, 10 and 100 s, each taken at the
// curve's point nearest in log tau (within a factor sqrt(2)) where the record reaches it.
// Channels are grouped by kind: "M1.x" -> x (y, z alike), "dist(A,B)" -> distance, any other
// name is its own kind; a kind's value is the geometric mean over its channels. The keys name
// the estimator of the session's curves ("x mdev@1s"). (monitor/channel_fingerprint.cc)
Fingerprint FingerprintOf(const StudyMember& session, Estimator estimator);

// One channel's fingerprint value: the key of its kind, before the geometric mean over the kind.
struct ChannelValue {
  std::string channel;  // "M1.x"
  std::string key;      // "x oadev@1s"
  double value = 0;
  double log_se = 0;
  double tau_s = 0;  // the curve's tau the value is at
};
std::vector<ChannelValue> ChannelValuesOf(const StudyMember& session, Estimator estimator);
// The fingerprint of a session's channel values: per key, the geometric mean over its channels.
Fingerprint CombineChannels(const std::vector<ChannelValue>& values);

struct BaselineValue {
  std::string key;
  double mean_log = 0;  // mean of ln value over the members
  double sd_log = 0;    // between-session SD of ln value (at least the members' mean log_se)
  int members = 0;
  // RMS over the members of their within-session log_se: the part of sd_log a session of the
  // members' length brings itself (0: unknown, a session's own error is then not added).
  double within_log_se = 0;
};

struct Baseline {
  int members = 0;
  std::vector<BaselineValue> values;  // the keys every member has
};

struct CheckOptions {
  int min_members = 5;  // a baseline of fewer sessions cannot estimate its spread
  double lambda = 0.2;  // EWMA weight of the newest session (0 < lambda <= 1)
  // Family-wise chance per session and statistic of a false alert / warning.
  double alert_alpha = 0.002;
  double warn_alpha = 0.05;

  bool IsValid(std::string* error) const;
};

// Throws SpecError for fewer than options.min_members members or members with no key in common.
Baseline BuildBaseline(const std::vector<Fingerprint>& members, const CheckOptions& options);

enum class Verdict { kOk, kWarn, kAlert };
const char* VerdictName(Verdict v);  // "ok", "warn", "alert"

struct CheckedValue {
  std::string key;
  double value = 0;
  double ratio = 0;   // value / the baseline's geometric mean
  double t = 0;       // this session alone
  double ewma_t = 0;  // the EWMA including this session
  Verdict verdict = Verdict::kOk;
  double tau_s = 0;  // as FingerprintValue::tau_s
  // The baseline's geometric mean exp(m_k) and the band exp(m_k -/+ alert_t s_k sqrt(1 + 1/n)):
  // above band_high the session's t alone is an alert.
  double baseline_geomean = 0, band_low = 0, band_high = 0;
};

// The EWMA of one baseline value as the next session's check starts from it.
struct EwmaChart {
  std::string key;
  double ewma = 0;   // e_j
  int sessions = 0;  // j, the sessions in the EWMA
};

struct RoomCheck {
  Verdict verdict = Verdict::kOk;
  std::vector<CheckedValue> values;  // the baseline's keys this session has
  std::string reason;                // the value that decided a warn or alert, in words
  double alert_t = 0, warn_t = 0;    // the critical values used
  // The charts after this session, one per baseline value in the baseline's order; all zero
  // after an alert (control-chart practice: the chart restarts, so a fixed room is ok at once).
  std::vector<EwmaChart> charts;
  // CheckRepeat: no new session, the charts are left as they were (the reason says so instead
  // of quoting an EWMA t that is only the chart's state, 0 after a restart).
  bool repeat = false;
};

// Checks `sessions.back()` against the baseline; `sessions` are the sessions checked since the
// baseline was made, oldest first (the EWMA runs over them). Throws SpecError when sessions is
// empty or the last one has no baseline key.
RoomCheck CheckSession(const Baseline& baseline, const std::vector<Fingerprint>& sessions,
                       const CheckOptions& options);

// The same check in O(1): `session` given the charts the previous check left (its
// RoomCheck::charts; empty, or a key missing, for a chart that has not started). Throws
// SpecError when the session has no baseline key.
RoomCheck CheckNextSession(const Baseline& baseline, const Fingerprint& session,
                           const std::vector<EwmaChart>& charts, const CheckOptions& options);

// A session as a chart counts it: its job's id (the order the charts run in: watch-dir submits
// a room's recordings in recording order) and its fingerprint on the baseline's scale.
struct ChartedSession {
  int64_t job_id = 0;
  Fingerprint fingerprint;
};
// The charts the next check of job `job_id` starts from: the sessions of lower job id replayed
// in id order (CheckNextSession: lambda, a restart after an alerted session), however late
// their checks were stored (two workers, a job re-queued after a crash). Sessions with none of
// the baseline's values move nothing; those of job_id or higher are left out.
std::vector<EwmaChart> ChartsBefore(const Baseline& baseline, std::vector<ChartedSession> sessions,
                                    int64_t job_id, const CheckOptions& options);

// Whether the session has some value of the baseline (a session without is not checked and
// leaves the charts as they are).
bool HasBaselineValue(const Baseline& baseline, const Fingerprint& session);

// One note per baseline kind the session has no value of ("y: not compared: the job has no y
// channel") and per key of a kind it has but whose tau it does not reach ("x oadev@10s: not
// compared: the job's curve does not reach 10 s"), so no row disappears in silence.
std::vector<std::string> NotComparedNotes(const Baseline& baseline, const Fingerprint& session);

// A job whose recording was checked against the baseline before (or is one of its members) is
// no new session: its check has this session's t, and the EWMA as it stood after the counted
// `sessions` (oldest first; empty: the EWMA is 0), not advanced by the repeat.
RoomCheck CheckRepeat(const Baseline& baseline, const std::vector<Fingerprint>& sessions,
                      const Fingerprint& repeat, const CheckOptions& options);
// The same in O(1) from the charts the previous check left: the reply's charts are `charts`
// unchanged (the next new session continues from them).
RoomCheck CheckRepeat(const Baseline& baseline, const Fingerprint& repeat,
                      const std::vector<EwmaChart>& charts, const CheckOptions& options);

// A session analysed over other channels of a kind than the baseline's members (--channels M1
// against members with M1 and M2). A geometric mean over m channels has a between-session
// variance that depends on m (the channels' own scatter shrinks as 1/m) and a mean that depends
// on which channels (markers differ), so the baseline's value is not this session's reference.
// The reference is re-derived from the members' own values over the channels the session and
// every member have (`matched`); the session's value on the baseline's scale (`on_scale`: the
// same standardised deviation r against `baseline`) is what enters its check and the EWMA.
// (monitor/channel_match.cc)
struct ChannelMatch {
  Baseline matched;                // the members' values over the compared channels
  Fingerprint session;             // the session's values over the compared channels
  Fingerprint on_scale;            // the session's values mapped onto the baseline's scale
  std::vector<std::string> notes;  // "x: compared over M1.x (the members have M1.x, M2.x)"
};
// `baseline` is BuildBaseline of the members' CombineChannels over the channels every member
// has (SharedChannelValues). Throws SpecError when no key has a channel in common.
ChannelMatch MatchChannels(const Baseline& baseline,
                           const std::vector<std::vector<ChannelValue>>& members,
                           const std::vector<ChannelValue>& session, const CheckOptions& options);
// The members' values restricted to the channels every member has at each key, and a note per
// key for a channel some members lack.
std::vector<std::vector<ChannelValue>> SharedChannelValues(
    const std::vector<std::vector<ChannelValue>>& members, std::vector<std::string>* notes);
// The check of a matched session (CheckSession or CheckRepeat on `on_scale`) shown with the
// session's own values: value and ratio against the matched reference.
void ShowMatchedValues(const ChannelMatch& match, RoomCheck* check);

// Exposed for tests: the upper quantile of Student's t with `dof` degrees of freedom
// (t with P(T > t) = p, 0 < p < 1, dof > 0) and its upper tail.
double StudentTUpperQuantile(double p, double dof);
double StudentTUpperTail(double t, double dof);

}  // namespace mocapnoise
