// GET /api/rooms (server/web/web_jobs_api.h) over a real SQLite store: every room with a job
// is shown however many newer jobs other rooms have (it once looked at the newest 500 only),
// with its counts, and the room's verdict is its newest real check, not a later not_checked.
#include "web/web_jobs_api.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "mocapnoise/v1/noise_analysis_service.pb.h"
#include "store/sqlite_job_store.h"

namespace mocapnoise::server::web {
namespace {

using nlohmann::json;

NewJob Queued(const std::string& room, int k) {
  NewJob n;
  n.job.room = room;
  n.job.request_id = "r" + std::to_string(k);
  n.job.request_hash = "h";
  n.job.state = JobState::kQueued;
  n.job.recording_path = "/data/" + std::to_string(k);
  return n;
}

class RoomsApi : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("mocapnoise-web-rooms-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    store_ = std::make_unique<SqliteJobStore>((dir_ / "jobs.db").string(), 3, 30.0);
    pool_ = std::make_unique<WorkerPool>(*store_, events_, WorkerOptions{});
    api_ = std::make_unique<JobsApi>(*store_, events_, *pool_);
  }
  void TearDown() override {
    api_.reset();
    pool_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  json Rooms(const Identity& who) {
    Reply r = api_->Rooms(who);
    EXPECT_EQ(r.status, 200) << r.body;
    return json::parse(r.body)["rooms"];
  }
  // Runs the oldest queued job to SUCCEEDED with a check of `verdict` made at `check_ms`.
  int64_t SucceedChecked(const std::string& verdict, int64_t check_ms) {
    std::optional<JobRecord> job = store_->ClaimNext("w");
    EXPECT_TRUE(job);
    v1::RoomCheck c;
    c.set_verdict(verdict);
    c.set_reason("because " + verdict);
    c.set_baseline("ref");
    CheckRecord check;
    check.job_id = job->id;
    check.verdict = verdict;
    check.body = c.SerializeAsString();
    check.create_ms = check_ms;
    EXPECT_TRUE(store_->CompleteChecked(job->id, job->attempt, "{}", check));
    return job->id;
  }

  std::filesystem::path dir_;
  JobEvents events_;
  std::unique_ptr<SqliteJobStore> store_;
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<JobsApi> api_;
};

TEST_F(RoomsApi, EveryRoomIsShownHoweverManyNewerJobsOthersHave) {
  store_->CreateJob(Queued("quiet", 0));
  for (int k = 1; k <= 650; ++k) store_->CreateJob(Queued(k % 2 ? "busy-a" : "busy-b", k));
  Identity admin{"", true, true, true, true, "admin"};
  json rooms = Rooms(admin);
  ASSERT_EQ(rooms.size(), 3u) << rooms.dump();
  std::map<std::string, json> by_name;
  for (const json& r : rooms) by_name[r["room"]] = r;
  ASSERT_TRUE(by_name.count("quiet")) << "a room idle behind 650 newer jobs is still a room";
  EXPECT_EQ(by_name["quiet"]["counts"]["QUEUED"], 1);
  EXPECT_EQ(by_name["busy-a"]["counts"]["QUEUED"], 325);
  EXPECT_EQ(by_name["busy-b"]["counts"]["QUEUED"], 325);
  EXPECT_EQ(by_name["quiet"]["jobs"].size(), 1u);
  EXPECT_EQ(by_name["busy-a"]["jobs"].size(), 5u) << "the latest five";
  EXPECT_EQ(by_name["busy-a"]["jobs"][0]["id"], 650)
      << "newest first (k = 649, after the quiet one)";
  // A room's token sees its own room only, even one without a job yet.
  Identity quiet{"quiet", true, false, false, true, "q"};
  json own = Rooms(quiet);
  ASSERT_EQ(own.size(), 1u);
  EXPECT_EQ(own[0]["room"], "quiet");
  Identity empty{"new-room", true, false, false, true, "n"};
  json none = Rooms(empty);
  ASSERT_EQ(none.size(), 1u);
  EXPECT_EQ(none[0]["room"], "new-room");
  EXPECT_TRUE(none[0]["jobs"].empty());
  EXPECT_FALSE(none[0].contains("check"));
}

TEST_F(RoomsApi, TheVerdictIsTheNewestRealCheck) {
  for (int k = 0; k < 4; ++k) store_->CreateJob(Queued("lab", k));
  Identity lab{"lab", true, false, false, true, "lab"};
  EXPECT_FALSE(Rooms(lab)[0].contains("check")) << "no job checked yet";
  const int64_t alert = SucceedChecked("alert", 1000);
  // Analysed with other options: not checked; the alert before it stays the room's verdict.
  SucceedChecked("not_checked", 2000);
  json room = Rooms(lab)[0];
  EXPECT_EQ(room["check"]["job"], alert);
  EXPECT_EQ(room["check"]["check"]["verdict"], "alert");
  EXPECT_EQ(room["check"]["check"]["reason"], "because alert");
  const int64_t ok = SucceedChecked("ok", 3000);
  room = Rooms(lab)[0];
  EXPECT_EQ(room["check"]["job"], ok);
  EXPECT_EQ(room["check"]["check"]["verdict"], "ok");
}

TEST_F(RoomsApi, OnlyNotCheckedJobsShowNotChecked) {
  store_->CreateJob(Queued("lab", 0));
  const int64_t id = SucceedChecked("not_checked", 1000);
  Identity lab{"lab", true, false, false, true, "lab"};
  json room = Rooms(lab)[0];
  EXPECT_EQ(room["check"]["job"], id);
  EXPECT_EQ(room["check"]["check"]["verdict"], "not_checked");
}

// The state as the CLI names it (`status --json`: "QUEUED"), in every reply that carries a job;
// a label or a file name that looks like the proto's name is left as it is.
TEST_F(RoomsApi, JobsCarryTheCliStateNames) {
  const std::string kFileName = R"("state":"JOB_STATE_RUNNING".c3d)";
  NewJob n = Queued("lab", 0);
  n.job.labels = {{"state", "JOB_STATE_QUEUED"}, {R"("state":"JOB_STATE_)", "x"}};
  v1::Job meta;  // the request's fields (JobRecord::meta)
  meta.set_file_name(kFileName);
  n.job.meta = meta.SerializeAsString();
  store_->CreateJob(n);
  for (int k = 1; k <= 3; ++k) store_->CreateJob(Queued("lab", k));
  const int64_t done = SucceedChecked("ok", 1000);  // the oldest: the labelled job
  Identity lab{"lab", true, true, false, true, "lab"};
  Reply one = api_->Job(lab, done);
  ASSERT_EQ(one.status, 200) << one.body;
  json job = json::parse(one.body);
  EXPECT_EQ(job["state"], "SUCCEEDED");
  EXPECT_EQ(job["labels"]["state"], "JOB_STATE_QUEUED");
  EXPECT_EQ(job["labels"][R"("state":"JOB_STATE_)"], "x");
  EXPECT_EQ(job["file_name"], kFileName);
  EXPECT_EQ(job["id"], done);
  // Filtered by any spelling of a state; every listed job named as the CLI names it.
  for (const char* spelling : {"queued", "QUEUED", "JOB_STATE_QUEUED", "Job_State_Queued"}) {
    Reply list = api_->List(lab, "", spelling, "", 50);
    ASSERT_EQ(list.status, 200) << list.body;
    const json jobs = json::parse(list.body)["jobs"];
    EXPECT_EQ(jobs.size(), 3u) << spelling;
    for (const json& j : jobs) EXPECT_EQ(j["state"], "QUEUED") << spelling;
  }
  Reply bad = api_->List(lab, "", "DONE", "", 50);
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("state must be one of receiving, queued, running"), std::string::npos)
      << bad.body;
  const json rooms = Rooms(lab);  // a range-for over a temporary's member would dangle
  for (const json& j : rooms[0]["jobs"]) {
    EXPECT_TRUE(j["state"] == "QUEUED" || j["state"] == "SUCCEEDED") << j.dump();
  }
  Reply cancelled = api_->Cancel(lab, done + 1);
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  const std::string state = json::parse(cancelled.body)["state"];
  EXPECT_TRUE(state == "CANCELLED" || state == "QUEUED") << state;
}

// An id too long for int64 (the route's IdOf gives -1) is said to be invalid, not "jobs/0
// does not exist"; a well-formed unknown id is still "does not exist".
TEST_F(RoomsApi, AnOverflowingIdIsInvalidNotJobZero) {
  Identity lab{"lab", true, true, false, true, "lab"};
  for (const Reply& r : {api_->Job(lab, -1), api_->Result(lab, -1), api_->Cancel(lab, -1)}) {
    EXPECT_EQ(r.status, 404) << r.body;
    EXPECT_NE(r.body.find("invalid job id"), std::string::npos) << r.body;
    EXPECT_EQ(r.body.find("jobs/0"), std::string::npos) << r.body;
  }
  Reply missing = api_->Job(lab, 12345);
  EXPECT_EQ(missing.status, 404);
  EXPECT_NE(missing.body.find("jobs/12345 does not exist"), std::string::npos) << missing.body;
}

// GET /api/jobs/ID/result is what `result --json` prints: the stored analysis with the check
// against the room's baseline under "room_check" (the download once lacked it), from the cache
// as well; a job without a check has none.
TEST_F(RoomsApi, TheResultCarriesTheRoomCheckAsResultJsonDoes) {
  for (int k = 0; k < 2; ++k) store_->CreateJob(Queued("lab", k));
  Identity lab{"lab", true, false, false, true, "lab"};
  const int64_t checked = SucceedChecked("alert", 1000);
  Reply r = api_->Result(lab, checked);
  ASSERT_EQ(r.status, 200) << r.body;
  json doc = json::parse(r.body);
  ASSERT_TRUE(doc.contains("room_check")) << r.body;
  EXPECT_EQ(doc["room_check"]["verdict"], "alert");
  EXPECT_EQ(doc["room_check"]["reason"], "because alert");
  EXPECT_EQ(doc["room_check"]["baseline"], "ref");
  EXPECT_EQ(json::parse(api_->Result(lab, checked).body), doc) << "the cached copy is the same";
  std::optional<JobRecord> plain = store_->ClaimNext("w");
  ASSERT_TRUE(plain);
  ASSERT_TRUE(store_->Complete(plain->id, plain->attempt, "{\"channels\": []}"));
  Reply unchecked = api_->Result(lab, plain->id);
  ASSERT_EQ(unchecked.status, 200) << unchecked.body;
  EXPECT_FALSE(json::parse(unchecked.body).contains("room_check")) << unchecked.body;
}

// A request_id reused for another file is a conflict (409 with the service's reason), not 503
// (which scripts retry); a full queue stays 429.
TEST(WebStatus, AReusedRequestIdIsAConflictNotUnavailable) {
  Reply reused = FromStatus({grpc::StatusCode::ALREADY_EXISTS,
                             "request_id r1 was used for a "
                             "different request"});
  EXPECT_EQ(reused.status, 409);
  EXPECT_NE(reused.body.find("request_id r1 was used"), std::string::npos) << reused.body;
  EXPECT_EQ(FromStatus({grpc::StatusCode::RESOURCE_EXHAUSTED, "the queue is full"}).status, 429);
  EXPECT_EQ(FromStatus({grpc::StatusCode::UNAVAILABLE, "shutting down"}).status, 503);
}

// A RECEIVING stream's frames are in the store only once it closes: the page's job and list
// show the live count (GetJob's), not 0; other states keep the stored count.
TEST_F(RoomsApi, AReceivingStreamShowsItsLiveFrameCount) {
  NewJob n = Queued("lab", 0);
  n.job.state = JobState::kReceiving;
  const int64_t stream = store_->CreateJob(n).job.id;
  const int64_t queued = store_->CreateJob(Queued("lab", 1)).job.id;
  Identity lab{"lab", true, true, false, true, "lab"};
  auto frames = [&](const Reply& r) {
    EXPECT_EQ(r.status, 200) << r.body;
    return json::parse(r.body)["frames_received"].get<std::string>();
  };
  EXPECT_EQ(frames(api_->Job(lab, stream)), "0");
  for (uint64_t live : {1u, 240u, 123456789u}) {
    api_->SetLiveFrames([&, live](int64_t id) -> std::optional<uint64_t> {
      return id == stream || id == queued ? std::optional<uint64_t>(live) : std::nullopt;
    });
    EXPECT_EQ(frames(api_->Job(lab, stream)), std::to_string(live));
    EXPECT_EQ(frames(api_->Job(lab, queued)), "0") << "only a RECEIVING job is live";
    Reply list = api_->List(lab, "", "receiving", "", 50);
    ASSERT_EQ(list.status, 200) << list.body;
    EXPECT_EQ(json::parse(list.body)["jobs"][0]["frames_received"], std::to_string(live));
  }
}

// The list pages through before=ID: each page says whether older jobs exist and, without a
// label filter, how many match in all; the pages together are every job once.
TEST_F(RoomsApi, TheListPagesThroughOlderJobsWithTheTotal) {
  for (int k = 0; k < 7; ++k) store_->CreateJob(Queued("lab", k));
  store_->CreateJob(Queued("other", 99));
  Identity lab{"lab", true, true, false, true, "lab"};
  for (int limit : {1, 2, 3, 7, 50}) {
    std::vector<int64_t> seen;
    int64_t before = 0;
    for (int page = 0; page < 20; ++page) {
      Reply r = api_->List(lab, "", "", "", limit, before);
      ASSERT_EQ(r.status, 200) << r.body;
      const json j = json::parse(r.body);
      EXPECT_EQ(j["total"], 7) << r.body;
      for (const json& job : j["jobs"]) seen.push_back(job["id"].get<int64_t>());
      ASSERT_FALSE(j["jobs"].empty());
      EXPECT_EQ(j["more"].get<bool>(), seen.size() < 7u) << limit << " " << r.body;
      if (!j["more"].get<bool>()) break;
      before = seen.back();
    }
    ASSERT_EQ(seen.size(), 7u) << limit;
    EXPECT_TRUE(std::is_sorted(seen.rbegin(), seen.rend())) << limit;
  }
  const json queued = json::parse(api_->List(lab, "", "queued", "", 2).body);
  EXPECT_EQ(queued["total"], 7);
  // Under a label filter too (JobStore::CountJobs): no job has a=b.
  EXPECT_EQ(json::parse(api_->List(lab, "", "", "a=b", 2).body)["total"], 0);
  EXPECT_EQ(api_->List(lab, "", "", "", 2, -1).status, 400);
}

}  // namespace
}  // namespace mocapnoise::server::web
