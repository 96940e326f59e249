// Room baselines (room_baseline.h): CreateBaseline builds on the study executor, since it reads
// every member's stored result; get, list and delete are single store calls.

#include <spdlog/spdlog.h>

#include "call_support.h"
#include "convert.h"
#include "error_status.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/report/escape.h"
#include "room_baseline.h"
#include "service.h"

namespace mocapnoise::server {

namespace {

bool ValidBaselineName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

Status CheckName(const std::string& name) {
  if (ValidBaselineName(name)) return Status::OK;
  return {
      StatusCode::INVALID_ARGUMENT,
      "name: a baseline's name is 1-64 characters of [A-Za-z0-9._-], got '" + Shown(name) + "'"};
}

Status NotFound(const std::string& room, const std::string& name) {
  return {StatusCode::NOT_FOUND, "room " + room + " has no baseline '" + Shown(name) + "'"};
}

Status ParseCreate(const v1::CreateBaselineRequest& r, BaselineQuery* q) {
  if (Status st = CheckName(r.name()); !st.ok()) return st;
  q->name = r.name();
  if (Status st = ParseSelectingLabels(r.labels(), kMaxBaselineLabels, &q->labels); !st.ok()) {
    return st;
  }
  if (r.last_n() < 0 || r.last_n() > kMaxBaselineMembers) {
    return {StatusCode::INVALID_ARGUMENT, "last_n: 0 (every matching job) to " +
                                              std::to_string(kMaxBaselineMembers) + ", got " +
                                              std::to_string(r.last_n())};
  }
  // Every job of a room is rarely a reference (alerted sessions, tests, other setups): the
  // members are chosen, by labels or as the last N (enough to measure a spread).
  const int min_members = CheckOptions{}.min_members;
  if (q->labels.empty() && r.last_n() == 0) {
    return {StatusCode::INVALID_ARGUMENT,
            "a baseline needs its members chosen: labels (--label KEY=VALUE) or last_n (--last "
            "N, N >= " +
                std::to_string(min_members) + "), got neither"};
  }
  if (r.last_n() > 0 && r.last_n() < min_members) {
    return {StatusCode::INVALID_ARGUMENT,
            "last_n: a baseline needs " + std::to_string(min_members) +
                " or more sessions to measure the spread between them, got --last " +
                std::to_string(r.last_n())};
  }
  q->last_n = r.last_n();
  const std::string estimator = r.estimator().empty() ? "oadev" : r.estimator();
  auto e = ParseEstimator(estimator);
  if (!e) return {StatusCode::INVALID_ARGUMENT, "estimator: unknown '" + Shown(estimator) + "'"};
  q->estimator = *e;
  return Status::OK;
}

}  // namespace

// Every baseline command of an admin names its room: an admin watches other rooms, and its own
// room's baselines (usually none) are never what it meant. A room no token names and that has
// no baseline is NOT_FOUND, so a mistyped --room says so instead of listing nothing.
Status NoiseAnalysisServiceImpl::BaselineRoom(const Identity& id, const std::string& asked,
                                              std::string* room) {
  if (id.authenticated && id.admin && asked.empty()) {
    return {StatusCode::INVALID_ARGUMENT,
            "room: an admin token acts on one room's baselines: name it (--room ROOM)"};
  }
  if (Status st = RoomFor(id, asked, room); !st.ok()) return st;
  const TokenTable* tokens = options_.tokens.get();
  if (asked.empty() || *room == (id.authenticated ? id.room : std::string("default")) ||
      (tokens && tokens->Rooms().count(*room))) {
    return Status::OK;
  }
  JobFilter jobs;
  jobs.room = *room;
  try {
    if (!store_.ListBaselines(*room).empty() || !store_.ListJobs(jobs, 0, 1).empty()) {
      return Status::OK;
    }
  } catch (const StoreError& e) {
    return StatusFor(e);
  }
  return {StatusCode::NOT_FOUND, "room '" + *room +
                                     "' is unknown: no token names it and it has no job and no "
                                     "baseline"};
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::CreateBaseline(
    grpc::CallbackServerContext* ctx, const v1::CreateBaselineRequest* request,
    v1::Baseline* response) {
  auto query = std::make_shared<BaselineQuery>();
  Status st = [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status s = RequireRole(id, Role::kSubmit); !s.ok()) return s;
    if (Status s = BaselineRoom(id, request->room(), &query->room); !s.ok()) return s;
    return ParseCreate(*request, query.get());
  }();
  return OnStudiesThread(ctx, st, [this, query, response]() -> Status {
    if (store_.GetBaseline(query->room, query->name)) {
      return {StatusCode::ALREADY_EXISTS, "room " + query->room + " already has a baseline '" +
                                              query->name + "' (delete it first)"};
    }
    std::optional<v1::Baseline> b = CreateRoomBaseline(store_, *query);
    if (!b) {  // another create of the same name won the race
      return {StatusCode::ALREADY_EXISTS,
              "room " + query->room + " already has a baseline '" + query->name + "'"};
    }
    *response = std::move(*b);
    spdlog::info("baseline {} of room={}: {} members, {} values", query->name, query->room,
                 response->jobs_size(), response->values_size());
    return Status();
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::GetBaseline(
    grpc::CallbackServerContext* ctx, const v1::GetBaselineRequest* request,
    v1::Baseline* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kRead); !st.ok()) return st;
    std::string room;
    if (Status st = BaselineRoom(id, request->room(), &room); !st.ok()) return st;
    if (Status st = CheckName(request->name()); !st.ok()) return st;
    const std::vector<BaselineRecord> all = store_.ListBaselines(room);
    for (const BaselineRecord& b : all) {
      if (b.name != request->name()) continue;
      *response = BaselineToProto(b, &b == &all.front());
      return Status::OK;
    }
    return NotFound(room, request->name());
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::ListBaselines(
    grpc::CallbackServerContext* ctx, const v1::ListBaselinesRequest* request,
    v1::ListBaselinesResponse* response) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kRead); !st.ok()) return st;
    std::string room;
    if (Status st = BaselineRoom(id, request->room(), &room); !st.ok()) return st;
    const std::vector<BaselineRecord> all = store_.ListBaselines(room);
    for (const BaselineRecord& b : all) {
      *response->add_baselines() = BaselineToProto(b, &b == &all.front());
    }
    return Status::OK;
  });
}

grpc::ServerUnaryReactor* NoiseAnalysisServiceImpl::DeleteBaseline(
    grpc::CallbackServerContext* ctx, const v1::DeleteBaselineRequest* request,
    v1::DeleteBaselineResponse* /*response*/) {
  return Answer(ctx, [&]() -> Status {
    Identity id = Caller(*ctx);
    if (Status st = RequireRole(id, Role::kSubmit); !st.ok()) return st;
    std::string room;
    if (Status st = BaselineRoom(id, request->room(), &room); !st.ok()) return st;
    if (Status st = CheckName(request->name()); !st.ok()) return st;
    if (!store_.DeleteBaseline(room, request->name())) return NotFound(room, request->name());
    // Its checks' gauges leave /metrics now, as they would at a restart.
    if (options_.metrics) ReexportRoomChecks(store_, *options_.metrics, room);
    spdlog::info("baseline {} of room={}: deleted", request->name(), room);
    return Status::OK;
  });
}

}  // namespace mocapnoise::server
