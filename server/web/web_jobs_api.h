#pragma once
// The JSON endpoints of the web interface over the job store, with the rights and room
// isolation of the gRPC API: a room's token sees and cancels its room's jobs only (another
// room's job is "not found", as GetJob answers), admin and auth-off see every room.
//   GET  /api/rooms                       every room: latest jobs, counts by state and the
//                                         baseline verdict of its newest check
//   GET  /api/jobs?room=&state=&label=k=v  newest first (at most `limit`, 50 by default)
//   GET  /api/jobs/{id}                   the job (mocapnoise.v1.Job as JSON) with progress
//   GET  /api/jobs/{id}/result            the stored analysis JSON (mocapnoise.analysis/1)
//   GET  /api/jobs/{id}/result.csv        the CSV `mocapnoise result --csv` writes (README --csv)
//   GET  /api/jobs/{id}/plot.svg          the plot as one SVG, `result --plot` (plot/plot.h)
//   POST /api/jobs/{id}/cancel            as CancelJob (role submit)

#include <grpcpp/support/status.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "auth.h"
#include "jobs.h"
#include "store/job_store.h"

namespace mocapnoise::server::web {

struct Reply {
  int status = 200;
  std::string body;
  std::string content_type = "application/json";
  // `body` gzipped already (a cached result), sent as it is to a client that takes gzip.
  std::shared_ptr<const std::string> gzipped = nullptr;
  std::string attachment = "";  // a file name: sent as a download (Content-Disposition)
};

enum class DownloadKind { kCsv, kSvg };

// {"error": message} with `status`.
Reply ErrorReply(int status, const std::string& message);
// A gRPC status as the HTTP status a browser and a script understand, with its message.
Reply FromStatus(const grpc::Status& status);

class JobsApi {
 public:
  JobsApi(JobStore& store, JobEvents& events, WorkerPool& pool)
      : store_(store), events_(events), pool_(pool) {}

  Reply Rooms(const Identity& caller);
  // `room`, `state` and `label` as the query gives them ("" when absent); `limit` 1..1000;
  // jobs older than `before_id` (0: from the newest). The reply has "more" (older jobs exist,
  // the next page is before= the last id) and "total" (label filter included).
  Reply List(const Identity& caller, const std::string& room, const std::string& state,
             const std::string& label, int limit, int64_t before_id = 0);
  Reply Job(const Identity& caller, int64_t id);
  Reply Result(const Identity& caller, int64_t id);
  Reply Cancel(const Identity& caller, int64_t id);
  // The CSV or the SVG of a job that SUCCEEDED (web_downloads.cc).
  Reply Download(const Identity& caller, int64_t id, DownloadKind kind);
  // The frames a RECEIVING stream has received so far (the store holds them only when the
  // stream closes), as GetJob reports them; unset: the stored count.
  using LiveFrames = std::function<std::optional<uint64_t>(int64_t job_id)>;
  void SetLiveFrames(LiveFrames f) { live_frames_ = std::move(f); }

 private:
  // The job as text (JobText) with a RECEIVING stream's live frame count.
  std::string Text(const JobRecord& record) const;
  LiveFrames live_frames_;
  // The job if `caller` may see it with `submit` rights (or read); else the reply to give.
  bool Visible(const Identity& caller, int64_t id, bool submit, JobRecord* job, Reply* refusal);
  // The room's baseline verdict: {job, file_name, check} of its newest check, or null.
  nlohmann::json LatestCheck(const std::string& room);

  JobStore& store_;
  JobEvents& events_;
  WorkerPool& pool_;

  // The newest results asked for, as stored and gzipped: a result never changes once its job
  // SUCCEEDED, and a job page (600 kB for 7 channels with --dynamic) is opened again and again.
  struct CachedResult {
    int64_t id = 0;
    std::string check_json;  // the room check it carries under "room_check" ("" none)
    std::shared_ptr<const std::string> plain, gzipped;
  };
  static constexpr size_t kCachedResults = 8;
  std::mutex cache_mu_;
  std::deque<CachedResult> cache_;  // newest first
};

}  // namespace mocapnoise::server::web
