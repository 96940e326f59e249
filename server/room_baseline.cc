#include "room_baseline.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "baseline_members.h"
#include "job_study.h"
#include "mocapnoise/api/timestamp.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/study_json.h"
#include "mocapnoise/study.h"

namespace mocapnoise::server {

namespace {

// Below this many members a baseline's limits are wide (README "How many members").
constexpr int kRecommendedMembers = 10;

std::vector<std::vector<ChannelValue>> MemberChannels(const pb::Baseline& b);

// The members' RMS within-session log_se per key, from their stored channel values as the
// baseline combined them (a baseline stored before it kept within_log_se).
std::map<std::string, double> MembersWithin(const pb::Baseline& b) {
  std::map<std::string, double> sum;
  std::map<std::string, int> count;
  for (const auto& m : SharedChannelValues(MemberChannels(b), nullptr)) {
    for (const FingerprintValue& v : CombineChannels(m).values) {
      sum[v.key] += v.log_se * v.log_se;
      ++count[v.key];
    }
  }
  for (auto& [key, s] : sum) s = std::sqrt(s / count[key]);
  return sum;
}

Baseline CoreBaseline(const pb::Baseline& b) {
  Baseline out;
  out.members = b.jobs_size();
  const bool stored = std::any_of(b.values().begin(), b.values().end(),
                                  [](const pb::BaselineValue& v) { return v.within_log_se() > 0; });
  const std::map<std::string, double> within =
      stored ? std::map<std::string, double>() : MembersWithin(b);
  for (const pb::BaselineValue& v : b.values()) {
    const auto w = within.find(v.key());
    out.values.push_back({v.key(), v.mean_log(), v.sd_log(), v.members(),
                          stored              ? v.within_log_se()
                          : w == within.end() ? 0
                                              : w->second});
  }
  return out;
}

// The fingerprint a stored check saw, on the baseline's scale: the value with the check's own
// t against `b` (t = r / sqrt(1 + 1/n), r = (ln v - m) / s), so a check compared over other
// channels (MatchChannels) enters the EWMA with the deviation it was judged by.
Fingerprint CheckedFingerprint(const pb::RoomCheck& c, const pb::Baseline& b) {
  const double n = b.jobs_size();
  Fingerprint f;
  for (const pb::CheckedValue& v : c.values()) {
    const std::string key = CurrentKey(v.key(), b.estimator());
    const auto base = std::find_if(b.values().begin(), b.values().end(),
                                   [&](const pb::BaselineValue& x) { return x.key() == key; });
    if (base == b.values().end()) continue;
    const double r = v.t() * std::sqrt(1 + 1 / n);
    f.values.push_back({key, std::exp(base->mean_log() + r * base->sd_log()), 0});
  }
  return f;
}

std::vector<std::vector<ChannelValue>> MemberChannels(const pb::Baseline& b) {
  std::vector<std::vector<ChannelValue>> out;
  for (const pb::MemberChannelValues& m : b.member_channels()) {
    std::vector<ChannelValue>& values = out.emplace_back();
    for (const pb::ChannelFingerprintValue& v : m.values()) {
      values.push_back({v.channel(), v.key(), v.value(), v.log_se()});
    }
  }
  return out;
}

// "" when every member has some key in common; else each member's keys, so the reader sees
// which channels or taus differ ("jobs/3 has x oadev@tau0, x oadev@1s; jobs/4 has none").
std::string NothingInCommon(const std::vector<Fingerprint>& members,
                            const std::vector<int64_t>& ids) {
  std::map<std::string, size_t> uses;
  for (const Fingerprint& f : members) {
    for (const FingerprintValue& v : f.values) ++uses[v.key];
  }
  for (const auto& [key, n] : uses) {
    if (n == members.size()) return "";
  }
  std::string out;
  for (size_t k = 0; k < members.size() && k < 3; ++k) {
    std::string keys;
    for (const FingerprintValue& v : members[k].values) keys += (keys.empty() ? "" : ", ") + v.key;
    out += (out.empty() ? "" : "; ") + JobName(ids[k]) + " has " +
           (keys.empty() ? "none (no curve point at tau0, 1, 10 or 100 s)" : keys);
  }
  return out + (members.size() > 3 ? "; ..." : "");
}

// "jobs/N": the first job of this recording (`digest`) among the baseline's members and the
// checks stored against it before this job's, or "" for a new session. The checks by one
// indexed read: a room's n-th check costs no more than its first.
std::string RepeatOf(JobStore& store, const BaselineRecord& active, const pb::Baseline& b,
                     const JobRecord& job, const std::string& digest) {
  if (digest.empty()) return "";
  for (int k = 0; k < b.member_recordings_size() && k < b.jobs_size(); ++k) {
    if (b.member_recordings(k) == digest) return b.jobs(k);
  }
  const std::optional<CheckRecord> first = store.FirstCheckOfRecording(active.id, digest, job.id);
  return first ? JobName(first->job_id) : "";
}

// The baseline's stored words as its members' analyses used them (EffectiveWords). A baseline
// stored before kept the flags as given ("--unit (from the file)"): those are read from its
// newest member's stored result, which analysed alike.
std::vector<std::string> StoredWordsAsUsed(JobStore& store, const pb::Baseline& b,
                                           std::vector<std::string> words) {
  const bool as_given = std::any_of(words.begin(), words.end(), [](const std::string& w) {
    return w == "--unit (from the file)" || w == "--rate (not given)";
  });
  nlohmann::json analysis = nlohmann::json::object();
  if (as_given && b.jobs_size() > 0) {
    try {
      const int64_t id = ParseJobName(b.jobs(b.jobs_size() - 1));
      if (const std::optional<std::string> r = id > 0 ? store.GetResult(id) : std::nullopt) {
        analysis = nlohmann::json::parse(*r);
      }
    } catch (const StoreError&) {
      throw;
    } catch (const std::exception&) {  // a member gone or unreadable: the words as stored
    }
  }
  return EffectiveWords(words, analysis);
}

pb::RoomCheck NotChecked(const std::string& baseline, const std::string& why) {
  pb::RoomCheck c;
  c.set_verdict("not_checked");
  c.set_baseline(baseline);
  c.set_reason(why);
  return c;
}

// The fingerprint a stored check entered the charts with: as it was stored, or for a check
// stored before it kept it, from its values' t (CheckedFingerprint).
Fingerprint ChartedFingerprint(const pb::RoomCheck& c, const pb::Baseline& b) {
  if (c.session().empty()) return CheckedFingerprint(c, b);
  Fingerprint f;
  for (const pb::ChannelFingerprintValue& v : c.session()) {
    f.values.push_back({CurrentKey(v.key(), b.estimator()), v.value(), v.log_se()});
  }
  return f;
}

// The EWMA charts job `job_id` continues: the baseline's checks of lower job ids (the order
// watch-dir submits a room's recordings in) replayed in id order, whatever order they were
// stored in (two workers, a job re-queued after a crash: a short recording submitted after a
// long one is checked first). A check stored late is thus charted at its place for every later
// check; a later job checked before it keeps the verdict it was given (README "Watching a room
// over time"). Repeats and not_checked jobs are no sessions.
std::vector<EwmaChart> PreviousCharts(JobStore& store, const BaselineRecord& active,
                                      const pb::Baseline& b, const Baseline& baseline,
                                      int64_t job_id) {
  std::vector<ChartedSession> sessions;
  for (const CheckRecord& earlier : store.ListChecks(active.id)) {
    pb::RoomCheck e;
    if (earlier.job_id >= job_id || earlier.verdict == "not_checked" ||
        !CheckToProto(earlier, &e) || !e.repeat_of().empty()) {
      continue;
    }
    sessions.push_back({earlier.job_id, ChartedFingerprint(e, b)});
  }
  return ChartsBefore(baseline, std::move(sessions), job_id, CheckOptions{});
}

pb::RoomCheck CheckToApi(const RoomCheck& c, const pb::Baseline& b) {
  pb::RoomCheck out;
  out.set_verdict(VerdictName(c.verdict));
  out.set_reason(c.reason);
  out.set_baseline(b.name());
  out.set_alert_t(c.alert_t);
  out.set_warn_t(c.warn_t);
  for (const CheckedValue& v : c.values) {
    pb::CheckedValue* p = out.add_values();
    p->set_key(v.key);
    p->set_value(v.value);
    p->set_ratio(v.ratio);
    p->set_t(v.t);
    p->set_ewma_t(v.ewma_t);
    p->set_verdict(VerdictName(v.verdict));
    p->set_tau_s(v.tau_s);
    std::string kind, estimator, tau;
    if (SplitFingerprintKey(v.key, &kind, &estimator, &tau)) p->set_kind(kind);
    p->set_estimator(b.estimator());
    p->set_baseline_geomean(v.baseline_geomean);
    p->set_band_low(v.band_low);
    p->set_band_high(v.band_high);
  }
  for (const EwmaChart& e : c.charts) {
    pb::EwmaChart* p = out.add_charts();
    p->set_key(e.key);
    p->set_ewma(e.ewma);
    p->set_sessions(e.sessions);
  }
  return out;
}

// The check of a job against `active`; throws what the check cannot get past (SpecError,
// CorruptRecord, StoreError).
pb::RoomCheck CheckAgainst(JobStore& store, const BaselineRecord& active, const JobRecord& job,
                           const JobMeta& meta, const std::string& result_json) {
  const pb::Baseline b = BaselineToProto(active, true);
  const auto estimator = ParseEstimator(b.estimator());
  if (!estimator) {
    return NotChecked(b.name(), "the baseline names an unknown estimator " + b.estimator());
  }
  const nlohmann::json analysis = nlohmann::json::parse(result_json);
  if (!HasCurve(analysis, b.estimator())) {
    const std::string asked = meta.spec.estimators().empty() ? "oadev" : meta.spec.estimators();
    return NotChecked(b.name(), "the estimator differs: the baseline is of " + b.estimator() +
                                    ", this job was analysed with --estimator " + asked + " (no " +
                                    b.estimator() + " curve to compare)");
  }
  // Only the words that move a fingerprint value, with the values the analyses used (a
  // baseline stored before that kept more, and the flags as given).
  const std::vector<std::string> want = FingerprintWords(
      StoredWordsAsUsed(store, b, {b.analysis_options().begin(), b.analysis_options().end()}),
      *estimator);
  const std::vector<std::string> mine =
      FingerprintWords(EffectiveWords(SpecWords(meta.spec), analysis), *estimator);
  if (const std::string why = AnalysedDifferently(mine, want, "the baseline has", "the members",
                                                  meta.spec.has_rate_hz());
      !why.empty()) {
    return NotChecked(b.name(), why);
  }
  if (const std::string why = NotStatic(analysis); !why.empty()) return NotChecked(b.name(), why);
  const std::string digest = RecordingDigest(job, meta);
  const std::string repeat_of = RepeatOf(store, active, b, job, digest);
  const StudyMember member =
      report::StudyMemberFromJson(meta.file_name, job.labels, analysis, *estimator);
  const Baseline core = CoreBaseline(b);
  const CheckOptions options;
  std::optional<ChannelMatch> match;
  Fingerprint session;
  if (b.member_channels_size() == b.jobs_size() && b.jobs_size() > 0) {
    match = MatchChannels(core, MemberChannels(b), ChannelValuesOf(member, *estimator), options);
    session = match->on_scale;
  } else {  // a baseline stored before it kept the members' channels
    session = FingerprintOf(member, *estimator);
  }
  const std::vector<EwmaChart> charts = PreviousCharts(store, active, b, core, job.id);
  // A repeat is no new session: its check shows the charts as they stood, unchanged.
  RoomCheck c = repeat_of.empty() ? CheckNextSession(core, session, charts, options)
                                  : CheckRepeat(core, session, charts, options);
  if (match) ShowMatchedValues(*match, &c);
  pb::RoomCheck out = CheckToApi(c, b);
  if (!repeat_of.empty()) {
    out.set_reason("a repeat of " + repeat_of + " (the same recording): no new session" +
                   (c.reason.empty() ? "" : "; " + c.reason));
  }
  out.set_recording_sha256(digest);
  out.set_repeat_of(repeat_of);
  for (const FingerprintValue& v : session.values) {
    pb::ChannelFingerprintValue* p = out.add_session();
    p->set_key(v.key);
    p->set_value(v.value);
    p->set_log_se(v.log_se);
  }
  if (match) {
    for (const std::string& n : match->notes) out.add_notes(n);
  }
  // The baseline's kinds and taus this job has no value of: named, not dropped in silence.
  for (const std::string& n : NotComparedNotes(core, FingerprintOf(member, *estimator))) {
    out.add_notes(n);
  }
  return out;
}

}  // namespace

bool SplitFingerprintKey(const std::string& key, std::string* kind, std::string* estimator,
                         std::string* tau) {
  // The kind may hold spaces ("dist(M1, M2)"): the estimator word is after the last space.
  const auto space = key.rfind(' ');
  const auto at = key.rfind('@');
  if (space == std::string::npos || at == std::string::npos || at < space || space == 0) {
    return false;
  }
  *kind = key.substr(0, space);
  *estimator = key.substr(space + 1, at - space - 1);
  *tau = key.substr(at + 1);
  return !estimator->empty() && !tau->empty();
}

std::optional<pb::Baseline> CreateRoomBaseline(JobStore& store, const BaselineQuery& q) {
  const CheckOptions options;
  BaselineMembers members;
  std::vector<std::string> left_out;
  std::vector<Candidate> candidates;
  size_t static_count = 0;
  size_t channels = 0;  // the newest members' channel count (OfMostChannels)
  // --last N counts members: a job left out for its length or channels is replaced by the next
  // older one.
  for (BaselineQuery round = q;;) {
    members = ChooseMembers(store, round);
    left_out = members.left_out;
    candidates.clear();
    for (size_t k = 0; k < members.ids.size(); ++k) {
      const int64_t id = members.ids[k];
      const StudyMember member =
          report::StudyMemberFromJson(JobName(id), {}, members.analyses[k], q.estimator);
      candidates.push_back({id, RecordingLengthS(members.analyses[k]), members.digests[k],
                            ChannelValuesOf(member, q.estimator)});
    }
    static_count = candidates.size();
    candidates = OfOneLength(std::move(candidates), &left_out);
    candidates = OfMostChannels(std::move(candidates), &left_out, &channels);
    const int missing = q.last_n - static_cast<int>(candidates.size());
    if (q.last_n == 0 || missing <= 0 || !members.stopped_at_last ||
        round.last_n >= kMaxBaselineMembers) {
      break;
    }
    round.last_n = std::min(round.last_n + missing, kMaxBaselineMembers);
  }
  if (q.last_n > 0 && static_cast<int>(candidates.size()) > q.last_n) {  // the newest N
    candidates.erase(candidates.begin(), candidates.end() - q.last_n);
  }
  for (const std::string& why : left_out) {
    spdlog::info("baseline {} of room={}: {} left out", report::Escaped(q.name), q.room,
                 report::Escaped(why));
  }
  pb::Baseline out;
  out.set_name(q.name);
  out.set_room(q.room);
  for (const auto& [k, v] : q.labels) out.add_labels(k + "=" + v);
  out.set_last_n(q.last_n);
  out.set_estimator(std::string(EstimatorName(q.estimator)));
  for (std::string& w : members.words) out.add_analysis_options(std::move(w));
  if (static_cast<int>(candidates.size()) < options.min_members) {
    throw SpecError("a baseline needs " + std::to_string(options.min_members) +
                    " or more static sessions of about one length; of the " +
                    std::to_string(static_count) + " SUCCEEDED static jobs of room " + q.room +
                    " (" + Selection(q) + ") analysed alike " + std::to_string(candidates.size()) +
                    " are of one length" +
                    (left_out.empty() ? "" : "; left out: " + left_out.back()));
  }
  BaselineRecord record;
  std::vector<std::vector<ChannelValue>> per_channel;
  for (const Candidate& c : candidates) {
    record.member_ids.push_back(c.job_id);
    out.add_jobs(JobName(c.job_id));
    out.add_member_recordings(c.digest);
    pb::MemberChannelValues* m = out.add_member_channels();
    for (const ChannelValue& v : c.values) {
      pb::ChannelFingerprintValue* p = m->add_values();
      p->set_channel(v.channel);
      p->set_key(v.key);
      p->set_value(v.value);
      p->set_log_se(v.log_se);
    }
    per_channel.push_back(c.values);
  }
  // Each value over the channels every member has (a geometric mean over other channels is
  // another quantity), and what the baseline has not: channels and taus some members lack.
  std::vector<std::string> notes;
  std::vector<Fingerprint> fingerprints;
  for (const auto& v : SharedChannelValues(per_channel, &notes)) {
    fingerprints.push_back(CombineChannels(v));
  }
  if (const std::string why = NothingInCommon(fingerprints, record.member_ids); !why.empty()) {
    throw SpecError("the baseline's " + std::to_string(fingerprints.size()) +
                    " members have no fingerprint value in common: " + why);
  }
  for (std::string& n : MissingValueNotes(fingerprints)) notes.push_back(std::move(n));
  for (std::string& n : notes) out.add_notes(std::move(n));
  for (const std::string& why : left_out) out.add_left_out(why);
  const Baseline built = BuildBaseline(fingerprints, options);
  if (built.members < kRecommendedMembers && !built.values.empty()) {
    // The alert limit a session's t must pass: Student t with members - 1 degrees of freedom,
    // Sidak-corrected over the values (as room_check.cc's Judge; docs/method.md section 13).
    const double alert_t = StudentTUpperQuantile(
        SidakPerTestAlpha(options.alert_alpha, static_cast<double>(built.values.size())),
        built.members - 1);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2f", alert_t);
    out.add_notes(std::to_string(built.members) + " members: a session alerts only above t " + buf +
                  " over these " + std::to_string(built.values.size()) + " values; " +
                  std::to_string(kRecommendedMembers) +
                  " or more members are recommended (the limits shrink with more members)");
  }
  for (const BaselineValue& v : built.values) {
    pb::BaselineValue* p = out.add_values();
    p->set_key(v.key);
    p->set_geomean(std::exp(v.mean_log));
    p->set_mean_log(v.mean_log);
    p->set_sd_log(v.sd_log);
    p->set_members(v.members);
    p->set_within_log_se(v.within_log_se);
  }
  record.room = q.room;
  record.name = q.name;
  record.selection = Selection(q);
  record.body = out.SerializeAsString();
  std::optional<BaselineRecord> stored = store.CreateBaseline(record);
  if (!stored) return std::nullopt;
  return BaselineToProto(*stored, true);
}

pb::Baseline BaselineToProto(const BaselineRecord& record, bool active) {
  pb::Baseline b;
  if (!b.ParseFromString(record.body)) {
    throw CorruptRecord("the stored baseline " + record.name + " of room " + record.room +
                        " does not parse as a mocapnoise.v1.Baseline");
  }
  b.set_name(record.name);
  b.set_room(record.room);
  *b.mutable_create_time() = api::TimestampFromUnixMs(record.create_ms);
  b.set_active(active);
  for (pb::BaselineValue& v : *b.mutable_values()) v.set_key(CurrentKey(v.key(), b.estimator()));
  return b;
}

void ExportCheck(Metrics& metrics, const std::string& room, int64_t job_id,
                 const pb::RoomCheck& check, bool counted) {
  Metrics::RoomCheckGauges g;
  if (check.verdict() == "warn") {
    g.verdict = 1;
  } else if (check.verdict() == "alert") {
    g.verdict = 2;
  } else if (check.verdict() != "ok") {
    return;
  }
  g.job_id = job_id;
  g.repeat = !check.repeat_of().empty();
  g.check_time_s = double(check.check_time().seconds()) + 1e-9 * check.check_time().nanos();
  g.alert_t = check.alert_t();
  for (const pb::CheckedValue& v : check.values()) {
    Metrics::CheckedGauge value;
    if (!SplitFingerprintKey(v.key(), &value.kind, &value.estimator, &value.tau)) continue;
    value.value_mm = v.value();
    value.t = v.t();
    value.ewma_t = v.ewma_t();
    g.values.push_back(std::move(value));
  }
  metrics.SetRoomCheck(room, g, counted);
}

namespace {

// Each room's (or only `room`'s; empty: every room's) gauges from its stored checks.
void ExportStoredChecks(JobStore& store, Metrics& metrics, const std::string& room_only) {
  try {
    // Over every baseline of a room, not only the active one: a baseline created after an alert
    // must not hide that alert, nor the room's newest check, until the next job.
    struct Newest {
      std::optional<CheckRecord> latest, alerted;
    };
    std::map<std::string, Newest> rooms;
    for (const BaselineRecord& b : store.ListBaselines(room_only)) {
      Newest& room = rooms[b.room];
      for (CheckRecord& check : store.ListChecks(b.id)) {
        if (check.verdict == "not_checked") continue;
        if (check.verdict == "alert" &&
            (!room.alerted || check.create_ms >= room.alerted->create_ms)) {
          pb::RoomCheck c;
          if (CheckToProto(check, &c) && c.repeat_of().empty()) room.alerted = check;
        }
        if (!room.latest || check.job_id > room.latest->job_id) room.latest = std::move(check);
      }
    }
    for (const auto& [room, newest] : rooms) {
      for (const std::optional<CheckRecord>* check : {&newest.alerted, &newest.latest}) {
        pb::RoomCheck c;
        if (*check && CheckToProto(**check, &c)) {
          ExportCheck(metrics, room, (*check)->job_id, c, /*counted=*/false);
        }
      }
    }
  } catch (const StoreError& e) {
    spdlog::error("store: reading the rooms' latest checks for /metrics: {}", e.what());
  }
}

}  // namespace

void RestoreRoomChecks(JobStore& store, Metrics& metrics) {
  try {
    // A store from before the digests had their column: from each check's body, once.
    const int filled = store.FillCheckDigests([](const CheckRecord& record) {
      pb::RoomCheck c;
      return CheckToProto(record, &c) ? c.recording_sha256() : std::string();
    });
    if (filled > 0) spdlog::info("store: the recording digests of {} stored checks filled", filled);
  } catch (const StoreError& e) {
    spdlog::error("store: filling the stored checks' recording digests: {}", e.what());
  }
  ExportStoredChecks(store, metrics, "");
}

void ReexportRoomChecks(JobStore& store, Metrics& metrics, const std::string& room) {
  metrics.ClearRoomCheck(room);
  ExportStoredChecks(store, metrics, room);
}

void StoredCheckRefresher::Refresh(JobStore& store, Metrics& metrics) {
  std::map<std::string, std::vector<std::array<int64_t, 3>>> now;
  try {
    for (const BaselineRecord& b : store.ListBaselines("")) {
      const std::optional<CheckRecord> latest = store.LatestCheck(b.id, 0);
      now[b.room].push_back({b.id, latest ? latest->job_id : 0, latest ? latest->create_ms : 0});
    }
  } catch (const StoreError& e) {
    spdlog::error("store: reading the rooms' newest checks for /metrics: {}", e.what());
    return;
  }
  for (const auto& [room, state] : seen_) {
    if (!now.count(room)) metrics.ClearRoomCheck(room);  // its last baseline was deleted
  }
  for (const auto& [room, state] : now) {
    const auto was = seen_.find(room);
    if (was == seen_.end() || was->second != state) ReexportRoomChecks(store, metrics, room);
  }
  seen_ = std::move(now);
}

bool CheckToProto(const CheckRecord& record, pb::RoomCheck* check) {
  if (check->ParseFromString(record.body)) {
    *check->mutable_check_time() = api::TimestampFromUnixMs(record.create_ms);
    return true;
  }
  spdlog::warn("{}: its stored check ({} bytes) is not a serialized mocapnoise.v1.RoomCheck",
               JobName(record.job_id), record.body.size());
  check->Clear();
  return false;
}

std::optional<CheckRecord> CheckJob(JobStore& store, const JobRecord& job, const JobMeta& meta,
                                    const std::string& result_json, pb::RoomCheck* check) {
  const std::vector<BaselineRecord> baselines = store.ListBaselines(job.room);
  if (baselines.empty()) return std::nullopt;
  const BaselineRecord& active = baselines.front();
  try {
    *check = CheckAgainst(store, active, job, meta, result_json);
  } catch (const StoreError&) {
    throw;
  } catch (const std::exception& e) {  // SpecError, CorruptRecord, a result without the curve
    *check = NotChecked(active.name, e.what());
  }
  // The store stamps its own time on the record; this is the live copy /metrics reads.
  *check->mutable_check_time() = api::TimestampFromUnixMs(api::NowUnixMs());
  CheckRecord record;
  record.job_id = job.id;
  record.baseline_id = active.id;
  record.verdict = check->verdict();
  record.body = check->SerializeAsString();
  record.recording_sha256 = check->recording_sha256();
  return record;
}

}  // namespace mocapnoise::server
