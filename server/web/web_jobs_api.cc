#include "web/web_jobs_api.h"

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include <cctype>
#include <map>
#include <nlohmann/json.hpp>
#include <string_view>

#include "call_support.h"
#include "convert.h"
#include "mocapnoise/api/check_json.h"
#include "mocapnoise/api/job_state.h"
#include "require_role.h"
#include "room_baseline.h"
#include "web/web_compress.h"

namespace mocapnoise::server::web {

namespace {

using nlohmann::json;

// gRPC's status as the HTTP status a browser and a script understand.
int HttpStatus(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return 200;
    case grpc::StatusCode::INVALID_ARGUMENT:
      return 400;
    case grpc::StatusCode::UNAUTHENTICATED:
      return 401;
    case grpc::StatusCode::PERMISSION_DENIED:
      return 403;
    case grpc::StatusCode::NOT_FOUND:
      return 404;
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ALREADY_EXISTS:  // a request_id reused for another file: a conflict
    case grpc::StatusCode::ABORTED:
      return 409;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return 429;
    default:
      return 503;
  }
}

// The job as GetJob returns it, as text: JSON with the proto's field names (times in RFC 3339
// UTC; the page shows them in the browser's zone), "id" first, and the state named as the CLI
// names it (api::JobStateName, `mocapnoise status --json`): "SUCCEEDED", not the proto JSON's
// "JOB_STATE_SUCCEEDED". Not parsed back: the list prints 50 of them.
std::string JobText(const JobRecord& record, std::optional<uint64_t> frames_received) {
  v1::Job proto = JobToProto(record);
  if (frames_received) proto.set_frames_received(*frames_received);
  std::string text;
  google::protobuf::util::JsonPrintOptions opts;
  opts.preserve_proto_field_names = true;
  opts.always_print_primitive_fields = true;
  if (!google::protobuf::util::MessageToJsonString(proto, &text, opts).ok() || text.size() < 2 ||
      text.front() != '{') {
    return json{{"id", record.id},
                {"name", JobName(record.id)},
                {"state", api::JobStateName(proto.state())},
                {"room", record.room}}
        .dump();
  }
  // The proto prints its fields in field order: "name" (a string, its quotes escaped) and then
  // "state", so the first `"state":"` is the job's own, never a label's or the check's.
  constexpr std::string_view kState = R"("state":")";
  const size_t at = text.find(kState);
  const std::string printed = v1::JobState_Name(proto.state());
  if (at != std::string::npos && text.compare(at + kState.size(), printed.size(), printed) == 0) {
    text.replace(at + kState.size(), printed.size(), api::JobStateName(proto.state()));
  }
  // The printed object always has "name", so it is never empty: "{" + "id", + the rest.
  return "{\"id\":" + std::to_string(record.id) + "," + text.substr(1);
}

// The store failing is never the caller's fault: 503 with what failed, logged.
template <typename F>
Reply Guarded(const char* what, F f) {
  try {
    return f();
  } catch (const StoreError& e) {
    spdlog::error("web {}: {}", what, e.what());
    return ErrorReply(503, std::string("the job store failed: ") + e.what());
  }
}

}  // namespace

std::string JobsApi::Text(const JobRecord& record) const {
  std::optional<uint64_t> live;
  if (record.state == JobState::kReceiving && live_frames_) live = live_frames_(record.id);
  return JobText(record, live);
}

Reply ErrorReply(int status, const std::string& message) {
  return {status, json{{"error", message}}.dump()};
}

Reply FromStatus(const grpc::Status& st) {
  return ErrorReply(HttpStatus(st.error_code()), st.error_message());
}

bool JobsApi::Visible(const Identity& caller, int64_t id, bool submit, JobRecord* job,
                      Reply* refusal) {
  if (grpc::Status st = RequireRole(caller, submit ? Role::kSubmit : Role::kRead); !st.ok()) {
    *refusal = FromStatus(st);
    return false;
  }
  if (id < 0) {  // IdOf: more digits than an int64 holds
    *refusal = ErrorReply(404,
                          "invalid job id: a job id is a whole number from 1 to "
                          "9223372036854775807 (leading zeros allowed)");
    return false;
  }
  std::optional<JobRecord> found = id > 0 ? store_.GetJob(id) : std::nullopt;
  // Another room's job is not found, exactly as the gRPC API answers (service.cc Visible).
  if (!found || (caller.authenticated && !caller.admin && found->room != caller.room)) {
    *refusal = ErrorReply(404, JobName(id) + " does not exist");
    return false;
  }
  *job = std::move(*found);
  return true;
}

Reply JobsApi::Rooms(const Identity& caller) {
  return Guarded("rooms", [&] {
    if (grpc::Status st = RequireRole(caller, Role::kRead); !st.ok()) return FromStatus(st);
    const bool one_room = caller.authenticated && !caller.admin;
    // Every room with a job (one grouped query), not only those among the newest jobs.
    std::map<std::string, std::map<std::string, int64_t>> counts;
    if (one_room) {
      counts[caller.room] = store_.CountByState(caller.room);
    } else {
      counts = store_.CountByRoom();
    }
    constexpr int kLatestPerRoom = 5;
    json out = json::array();
    for (auto& [name, by_state] : counts) {
      JobFilter f;
      f.room = name;
      json room{{"room", name}, {"counts", by_state}, {"jobs", json::array()}};
      for (const JobRecord& r : store_.ListJobs(f, 0, kLatestPerRoom)) {
        room["jobs"].push_back(json::parse(Text(r)));
      }
      if (json check = LatestCheck(name); !check.is_null()) room["check"] = std::move(check);
      out.push_back(std::move(room));
    }
    return Reply{200, json{{"rooms", out}}.dump()};
  });
}

json JobsApi::LatestCheck(const std::string& room) {
  // Every job that succeeds while the room has a baseline is checked, so the room's verdict is
  // the newest check among its newest successes; one "not_checked" (a job analysed with other
  // options) does not hide the verdict before it.
  JobFilter f;
  f.room = room;
  f.state = JobState::kSucceeded;
  constexpr int kRecentSucceeded = 20;
  const JobRecord* best = nullptr;
  const JobRecord* unchecked = nullptr;
  std::vector<JobRecord> recent = store_.ListJobs(f, 0, kRecentSucceeded);
  for (const JobRecord& r : recent) {
    if (!r.check) continue;
    const bool real = r.check->verdict != "not_checked";
    const JobRecord*& slot = real ? best : unchecked;
    if (!slot || r.check->create_ms > slot->check->create_ms) slot = &r;
  }
  const JobRecord* chosen = best ? best : unchecked;
  if (!chosen) return nullptr;
  json j = json::parse(JobText(*chosen, std::nullopt));
  return json{{"job", j["id"]}, {"file_name", j["file_name"]}, {"check", j["check"]}};
}

Reply JobsApi::List(const Identity& caller, const std::string& room, const std::string& state,
                    const std::string& label, int limit, int64_t before_id) {
  return Guarded("list", [&] {
    if (grpc::Status st = RequireRole(caller, Role::kRead); !st.ok()) return FromStatus(st);
    JobFilter f;
    if (!room.empty() || (caller.authenticated && !caller.admin)) {
      if (grpc::Status st = RoomFor(caller, room, &f.room); !st.ok()) return FromStatus(st);
    }
    if (!state.empty()) {
      // Any spelling of a state: as the jobs' JSON has it (JOB_STATE_RUNNING), as the CLI's
      // JSON and --state have it (RUNNING), or as the pages show it (running).
      std::string name;
      for (char ch : state) name += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      if (name.starts_with("JOB_STATE_")) name = name.substr(std::string_view("JOB_STATE_").size());
      f.state = ParseJobState(name);
      if (!f.state) {
        return ErrorReply(400,
                          "state must be one of receiving, queued, running, succeeded, "
                          "failed, cancelled (any case, JOB_STATE_ prefix allowed); got '" +
                              Shown(state) + "'");
      }
    }
    if (!label.empty()) {
      const size_t eq = label.find('=');
      if (eq == std::string::npos || eq == 0) {
        return ErrorReply(400, "label filter must be key=value, got '" + Shown(label) + "'");
      }
      f.label_key = label.substr(0, eq);
      f.label_value = label.substr(eq + 1);
    }
    if (limit < 1 || limit > 1000) {
      return ErrorReply(400, "limit must be 1..1000, got " + std::to_string(limit));
    }
    if (before_id < 0) return ErrorReply(400, "before must be a job id (a whole number)");
    // One more than shown: whether older jobs exist.
    std::vector<JobRecord> found = store_.ListJobs(f, before_id, limit + 1);
    const bool more = found.size() > static_cast<size_t>(limit);
    if (more) found.pop_back();
    std::string body = "{\"jobs\":[";
    for (const JobRecord& r : found) {
      if (body.back() != '[') body += ',';
      body += Text(r);
    }
    body += "],\"more\":" + std::string(more ? "true" : "false");
    if (!f.label_key.empty()) {  // the counts by state know no labels
      body += ",\"total\":" + std::to_string(store_.CountJobs(f));
    } else {
      std::map<std::string, int64_t> counts;
      if (f.room.empty()) {
        for (const auto& [room_name, by_state] : store_.CountByRoom()) {
          for (const auto& [st, n] : by_state) counts[st] += n;
        }
      } else {
        counts = store_.CountByState(f.room);
      }
      int64_t total = 0;
      for (const auto& [st, n] : counts) {
        if (!f.state || st == JobStateName(*f.state)) total += n;
      }
      body += ",\"total\":" + std::to_string(total);
    }
    return Reply{200, body + "}"};
  });
}

Reply JobsApi::Job(const Identity& caller, int64_t id) {
  return Guarded("job", [&] {
    JobRecord job;
    Reply refusal;
    if (!Visible(caller, id, false, &job, &refusal)) return refusal;
    return Reply{200, Text(job)};
  });
}

Reply JobsApi::Result(const Identity& caller, int64_t id) {
  return Guarded("result", [&] {
    JobRecord job;
    Reply refusal;
    if (!Visible(caller, id, false, &job, &refusal)) return refusal;
    if (job.state != JobState::kSucceeded) {
      return ErrorReply(409, JobName(id) + " is " + JobStateName(job.state) +
                                 "; a result exists once it SUCCEEDED");
    }
    // As `result --json` (client/query_commands.cc): the check against the room's baseline
    // goes with the result under "room_check". A check may come after the job SUCCEEDED: the
    // cached copy is the one made with the same check.
    std::string check_json;
    if (job.check) {
      v1::RoomCheck check;
      if (CheckToProto(*job.check, &check) && api::HasCheck(check)) {
        check_json = api::CheckJson(check).dump();
      }
    }
    {
      std::lock_guard lock(cache_mu_);
      for (const CachedResult& c : cache_) {
        if (c.id == id && c.check_json == check_json) {
          return Reply{200, *c.plain, "application/json", c.gzipped};
        }
      }
    }
    std::optional<std::string> result = store_.GetResult(id);
    if (!result) return ErrorReply(500, "the result of " + JobName(id) + " is missing");
    if (!check_json.empty()) {
      nlohmann::json analysis = nlohmann::json::parse(*result, nullptr, false);
      if (!analysis.is_object()) {
        return ErrorReply(500, "the stored result of " + JobName(id) + " is not an analysis");
      }
      analysis["room_check"] = nlohmann::json::parse(check_json);
      *result = analysis.dump();
    }
    auto plain = std::make_shared<const std::string>(std::move(*result));
    auto gzipped = std::make_shared<const std::string>(Gzip(*plain));
    {
      std::lock_guard lock(cache_mu_);
      std::erase_if(cache_, [id](const CachedResult& c) { return c.id == id; });
      cache_.push_front({id, check_json, plain, gzipped});
      if (cache_.size() > kCachedResults) cache_.pop_back();
    }
    return Reply{200, *plain, "application/json", gzipped};
  });
}

Reply JobsApi::Cancel(const Identity& caller, int64_t id) {
  return Guarded("cancel", [&] {
    JobRecord job;
    Reply refusal;
    if (!Visible(caller, id, true, &job, &refusal)) return refusal;
    // As CancelJob (service.cc): the store first, then a running analysis here, then watchers.
    std::optional<JobRecord> updated = store_.RequestCancel(id, "requested from the web page");
    pool_.Cancel(id);
    events_.Publish(id);
    spdlog::info("job {} room={}: cancel requested from the web page", id, job.room);
    return Reply{200, Text(updated ? *updated : job)};
  });
}

}  // namespace mocapnoise::server::web
