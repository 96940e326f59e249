#pragma once
// Room baselines and job checks on the server (mocapnoise/monitor.h, docs/method.md §13): a
// baseline is built from stored results of a room's SUCCEEDED jobs, and every job of the room
// that succeeds afterwards is checked against the room's newest baseline before its result is
// stored, so the check is there as soon as the job is SUCCEEDED.

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "convert.h"
#include "metrics.h"
#include "mocapnoise/monitor.h"
#include "store/job_store.h"

namespace mocapnoise::server {

inline constexpr int kMaxBaselineMembers = 1000;
inline constexpr int kMaxBaselineLabels = 16;

struct BaselineQuery {
  std::string room;  // already checked against the caller's identity
  std::string name;
  std::vector<std::pair<std::string, std::string>> labels;  // a member carries every one
  int last_n = 0;                                           // > 0: only the newest last_n
  Estimator estimator = Estimator::kOadev;
};

// "x oadev@1s" -> kind "x", estimator "oadev", tau "1s" (the metrics' labels); false when the
// key is not of that form.
bool SplitFingerprintKey(const std::string& key, std::string* kind, std::string* estimator,
                         std::string* tau);

// Builds the baseline from the stored results of the members ChooseMembers picks
// (baseline_members.h) and stores it; the reply lists the jobs left out (left_out, stored with it).
// Throws SpecError when the members cannot make one (fewer than CheckOptions::min_members, no
// common fingerprint value), StoreError when the store fails. Nothing when the room already has a
// baseline of that name.
std::optional<pb::Baseline> CreateRoomBaseline(JobStore& store, const BaselineQuery& query);

// The stored baseline as the API shows it; `active` when it is the room's newest. Throws
// CorruptRecord when its body does not parse.
pb::Baseline BaselineToProto(const BaselineRecord& record, bool active);

// The check of a job whose analysis just finished (result_json), against its room's newest
// baseline; nothing when the room has none. A job that cannot be checked (other analysis
// options, none of the baseline's values) gets a check with verdict not_checked and why.
// Throws StoreError when the store fails.
std::optional<CheckRecord> CheckJob(JobStore& store, const JobRecord& job, const JobMeta& meta,
                                    const std::string& result_json, pb::RoomCheck* check);

// Job `job_id`'s check as the room's gauges (Metrics::SetRoomCheck); a not_checked check
// changes nothing. `counted`: false when restoring at start.
void ExportCheck(Metrics& metrics, const std::string& room, int64_t job_id,
                 const pb::RoomCheck& check, bool counted = true);

// After a restart: the digests of checks stored before they had a column (FillCheckDigests),
// and each room's gauges from the latest check against its newest baseline. A store failure is
// logged (the gauges then wait for the next check).
void RestoreRoomChecks(JobStore& store, Metrics& metrics);
// The room's gauges again from the checks against its remaining baselines, as at a restart
// (after DeleteBaseline: the deleted baseline's checks leave /metrics at once).
void ReexportRoomChecks(JobStore& store, Metrics& metrics, const std::string& room);

// The rooms' gauges as the store has them, for replicas sharing one store (PostgreSQL), where
// each replica sees only the checks it ran: at each call (each scrape), a room whose baselines
// or newest stored check changed since the last call (another replica checked a job or deleted
// a baseline) gets its gauges again from the store (ReexportRoomChecks); otherwise one indexed
// read per baseline. A store failure is logged and the gauges stay. One caller at a time.
class StoredCheckRefresher {
 public:
  void Refresh(JobStore& store, Metrics& metrics);

 private:
  // Per room, each baseline's id and its newest stored check (job id, time): what changed.
  std::map<std::string, std::vector<std::array<int64_t, 3>>> seen_;
};

// The stored check as the API shows it; false (and a warning in the log) when it is corrupt.
bool CheckToProto(const CheckRecord& record, pb::RoomCheck* check);

}  // namespace mocapnoise::server
