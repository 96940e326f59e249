// One JobStore contract, run against every backend: SQLite always, PostgreSQL when
// MOCAPNOISE_TEST_PG_DSN names a server (ctest starts a throw-away cluster for it).

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <pqxx/pqxx>
#include <thread>

#include "support/store_contract_fixture.h"

namespace mocapnoise::server {
namespace {

using testing_support::kLeaseS;
using testing_support::StoreContract;

// Checks, after the last test, that no test left its directory behind.
[[maybe_unused]] ::testing::Environment* const kNoTempLeftovers =
    ::testing::AddGlobalTestEnvironment(new testing_support::NoTempLeftovers);

TEST_P(StoreContract, CreateIsIdempotentAndDetectsConflicts) {
  JobStore& s = Store();
  CreateOutcome a = s.CreateJob(Job("r1"));
  EXPECT_TRUE(a.created);
  EXPECT_GT(a.job.id, 0);
  EXPECT_EQ(a.job.state, JobState::kQueued);
  EXPECT_EQ(a.job.meta, std::string("\0\x01\xff meta", 8)) << "binary meta round-trips";
  EXPECT_EQ(a.job.labels.at("camera_set"), "T40x10");
  CreateOutcome again = s.CreateJob(Job("r1"));
  EXPECT_FALSE(again.created);
  EXPECT_FALSE(again.conflict);
  EXPECT_EQ(again.job.id, a.job.id);
  CreateOutcome other = s.CreateJob(Job("r1", "room-a", "h2"));
  EXPECT_TRUE(other.conflict);
  CreateOutcome room_b = s.CreateJob(Job("r1", "room-b"));
  EXPECT_TRUE(room_b.created) << "request ids are per room";
  EXPECT_EQ(s.FindByRequest("room-b", "r1")->id, room_b.job.id);
  EXPECT_FALSE(s.FindByRequest("room-c", "r1"));
}

TEST_P(StoreContract, ClaimsOldestFirstOnceAndFencesAttempts) {
  JobStore& s = Store();
  int64_t first = s.CreateJob(Job("r1")).job.id;
  int64_t second = s.CreateJob(Job("r2")).job.id;
  auto c1 = s.ClaimNext("w1");
  auto c2 = s.ClaimNext("w2");
  ASSERT_TRUE(c1 && c2);
  EXPECT_EQ(c1->id, first);
  EXPECT_EQ(c2->id, second);
  EXPECT_EQ(c1->attempt, 1);
  EXPECT_EQ(c1->state, JobState::kRunning);
  EXPECT_FALSE(s.ClaimNext("w3")) << "nothing left";
  EXPECT_FALSE(s.Complete(first, 2, "{}")) << "a wrong attempt changes nothing";
  EXPECT_TRUE(s.Complete(first, 1, "{\"x\":1}"));
  EXPECT_FALSE(s.Complete(first, 1, "{\"x\":2}")) << "once";
  EXPECT_EQ(*s.GetResult(first), "{\"x\":1}");
  EXPECT_EQ(s.GetJob(first)->state, JobState::kSucceeded);
  EXPECT_TRUE(s.Fail(second, 1, "INVALID_ARGUMENT", "bad file"));
  auto failed = s.GetJob(second);
  EXPECT_EQ(failed->state, JobState::kFailed);
  EXPECT_EQ(failed->error_message, "bad file");
  EXPECT_FALSE(s.GetResult(second));
  auto counts = s.CountByState("");
  EXPECT_EQ(counts["SUCCEEDED"], 1);
  EXPECT_EQ(counts["FAILED"], 1);
  s.CreateJob(Job("r3", "room-b"));
  EXPECT_EQ(s.CountByState("")["QUEUED"], 1) << "every room";
  auto room_a = s.CountByState("room-a");
  EXPECT_EQ(room_a["SUCCEEDED"], 1);
  EXPECT_EQ(room_a["FAILED"], 1);
  EXPECT_EQ(room_a.count("QUEUED"), 0u) << "room-b's job is not room-a's";
  EXPECT_EQ(s.CountByState("room-b")["QUEUED"], 1);
  EXPECT_TRUE(s.CountByState("room-c").empty());
  // Every room with a job, each with the counts CountByState gives it.
  auto by_room = s.CountByRoom();
  EXPECT_EQ(by_room.size(), 2u);
  EXPECT_EQ(by_room["room-a"], s.CountByState("room-a"));
  EXPECT_EQ(by_room["room-b"], s.CountByState("room-b"));
  EXPECT_EQ(by_room.count("room-c"), 0u);
}

TEST_P(StoreContract, HeartbeatRenewsCarriesProgressAndCancellation) {
  JobStore& s = Store();
  int64_t id = s.CreateJob(Job("r1")).job.id;
  auto c = s.ClaimNext("w1");
  JobStore::Lease l = s.Heartbeat(id, c->attempt, 0.5, "fitting");
  EXPECT_TRUE(l.owned);
  EXPECT_FALSE(l.cancel_requested);
  EXPECT_DOUBLE_EQ(s.GetJob(id)->progress, 0.5);
  EXPECT_EQ(s.GetJob(id)->stage, "fitting");
  EXPECT_EQ(s.RequestCancel(id, "by CancelJob")->state, JobState::kRunning)
      << "running: flagged, not ended";
  l = s.Heartbeat(id, c->attempt, 0.6, "fitting");
  EXPECT_TRUE(l.cancel_requested);
  EXPECT_TRUE(s.MarkCancelled(id, c->attempt));
  EXPECT_FALSE(s.Heartbeat(id, c->attempt, 0.7, "x").owned);
  // A queued job is cancelled at once.
  int64_t q = s.CreateJob(Job("r2")).job.id;
  const auto cancelled = s.RequestCancel(q, "the stream went idle for 30 s");
  EXPECT_EQ(cancelled->state, JobState::kCancelled);
  EXPECT_EQ(cancelled->stage, "cancelled: the stream went idle for 30 s") << "the reason is kept";
  EXPECT_EQ(s.GetJob(q)->stage, "cancelled: the stream went idle for 30 s");
  EXPECT_FALSE(s.ClaimNext("w1"));
  int64_t no_reason = s.CreateJob(Job("r3")).job.id;
  EXPECT_EQ(s.RequestCancel(no_reason, "")->stage, "cancelled");
}

TEST_P(StoreContract, ExpiredLeasesAreRescuedAndTheZombieIsFenced) {
  JobStore& s = Store(/*max_attempts=*/2);
  int64_t id = s.CreateJob(Job("r1")).job.id;
  auto zombie = s.ClaimNext("w1");
  EXPECT_EQ(s.RescueExpired(), 0) << "a live lease is not rescued";
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(kLeaseS * 1000 + 300)));
  EXPECT_EQ(s.RescueExpired(), 1);
  EXPECT_EQ(s.GetJob(id)->state, JobState::kQueued);
  auto fresh = s.ClaimNext("w2");
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->attempt, 2);
  EXPECT_FALSE(s.Heartbeat(id, zombie->attempt, 0.9, "zombie").owned);
  EXPECT_FALSE(s.Complete(id, zombie->attempt, "{\"zombie\":true}"));
  EXPECT_TRUE(s.Complete(id, fresh->attempt, "{\"fresh\":true}"));
  EXPECT_EQ(*s.GetResult(id), "{\"fresh\":true}");
  // The attempt budget: a job whose worker dies max_attempts times is failed, not retried.
  int64_t poison = s.CreateJob(Job("r2")).job.id;
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(s.ClaimNext("w"));
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(kLeaseS * 1000 + 300)));
    s.RescueExpired();
  }
  auto p = s.GetJob(poison);
  EXPECT_EQ(p->state, JobState::kFailed);
  EXPECT_NE(p->error_message.find("poison"), std::string::npos) << p->error_message;
}

TEST_P(StoreContract, RequeueDoesNotSpendTheAttempt) {
  JobStore& s = Store();
  int64_t id = s.CreateJob(Job("r1")).job.id;
  auto c = s.ClaimNext("w1");
  EXPECT_TRUE(s.Requeue(id, c->attempt));
  auto again = s.ClaimNext("w1");
  EXPECT_EQ(again->attempt, 1);
}

TEST_P(StoreContract, ListFiltersAndPagesNewestFirst) {
  JobStore& s = Store();
  for (int i = 0; i < 5; ++i) s.CreateJob(Job("a" + std::to_string(i)));
  NewJob b = Job("b0", "room-b");
  b.job.labels = {{"camera_set", "T10"}};
  s.CreateJob(b);
  auto page1 = s.ListJobs({"room-a", std::nullopt, "", ""}, 0, 3);
  ASSERT_EQ(page1.size(), 3u);
  EXPECT_GT(page1[0].id, page1[1].id);
  auto page2 = s.ListJobs({"room-a", std::nullopt, "", ""}, page1.back().id, 3);
  EXPECT_EQ(page2.size(), 2u);
  EXPECT_EQ(s.ListJobs({"", std::nullopt, "camera_set", "T10"}, 0, 10).size(), 1u);
  EXPECT_EQ(s.ListJobs({"", JobState::kQueued, "", ""}, 0, 10).size(), 6u);
  EXPECT_EQ(s.QueuedCount(), 6);
  EXPECT_EQ(s.ListJobs({"", JobState::kRunning, "", ""}, 0, 10).size(), 0u);
  // CountJobs counts what ListJobs lists, whatever the filter.
  EXPECT_EQ(s.CountJobs({"", std::nullopt, "", ""}), 6);
  EXPECT_EQ(s.CountJobs({"room-a", std::nullopt, "", ""}), 5);
  EXPECT_EQ(s.CountJobs({"", std::nullopt, "camera_set", "T10"}), 1);
  EXPECT_EQ(s.CountJobs({"room-a", std::nullopt, "camera_set", "T10"}), 0);
  EXPECT_EQ(s.CountJobs({"", std::nullopt, "camera_set", "T11"}), 0);
  EXPECT_EQ(s.CountJobs({"room-b", JobState::kQueued, "camera_set", "T10"}), 1);
  EXPECT_EQ(s.CountJobs({"", JobState::kRunning, "", ""}), 0);
}

TEST_P(StoreContract, ReceivingJobsAndUploads) {
  JobStore& s = Store();
  NewJob stream = Job("s1");
  stream.job.state = JobState::kReceiving;
  stream.job.recording_path = "";
  int64_t id = s.CreateJob(stream).job.id;
  EXPECT_FALSE(s.ClaimNext("w")) << "a stream still receiving is not work";
  // The frames on disk so far, kept while it receives (and read back should the server stop).
  EXPECT_TRUE(s.NoteReceived(id, std::string("\0frames=1", 9)));
  EXPECT_EQ(s.GetJob(id)->meta, std::string("\0frames=1", 9));
  EXPECT_EQ(s.GetJob(id)->state, JobState::kReceiving);
  EXPECT_TRUE(s.FinishReceiving(id, "/data/s1.mnframes", 99, "meta2"));
  EXPECT_FALSE(s.NoteReceived(id, "late")) << "only a RECEIVING job: the final count stays";
  auto j = s.GetJob(id);
  EXPECT_EQ(j->state, JobState::kQueued);
  EXPECT_EQ(j->meta, "meta2");
  EXPECT_EQ(j->size_bytes, 99u);
  EXPECT_FALSE(s.CancelReceiving(id, "late", "meta3")) << "only a RECEIVING job";
  EXPECT_EQ(s.GetJob(id)->meta, "meta2");

  // A stream that broke: cancelled with its reason and the meta it had (its frame count).
  NewJob broken = Job("s2");
  broken.job.state = JobState::kReceiving;
  broken.job.recording_path = "";
  const int64_t broken_id = s.CreateJob(broken).job.id;
  EXPECT_TRUE(s.CancelReceiving(broken_id, "the stream ended: over the limit",
                                std::string("\0frames=7", 9)));
  auto b = s.GetJob(broken_id);
  EXPECT_EQ(b->state, JobState::kCancelled);
  EXPECT_EQ(b->stage, CancelledStage("the stream ended: over the limit"));
  EXPECT_EQ(b->meta, std::string("\0frames=7", 9));
  EXPECT_GT(b->end_ms, 0);
  // A stream the server's stop ended: FAILED (ABORTED) with its frame count, never work.
  NewJob stopped = Job("s3");
  stopped.job.state = JobState::kReceiving;
  stopped.job.recording_path = "";
  const int64_t stopped_id = s.CreateJob(stopped).job.id;
  EXPECT_EQ(s.KeepReceiving({stopped_id}), std::vector<int64_t>{}) << "still receiving";
  EXPECT_TRUE(s.FailReceiving(stopped_id, "the server stopped", std::string("\0frames=9", 9)));
  auto f = s.GetJob(stopped_id);
  EXPECT_EQ(f->state, JobState::kFailed);
  EXPECT_EQ(f->error_code, "ABORTED");
  EXPECT_EQ(f->error_message, "the server stopped");
  EXPECT_EQ(f->meta, std::string("\0frames=9", 9));
  EXPECT_GT(f->end_ms, 0);
  EXPECT_FALSE(s.FailReceiving(stopped_id, "again", "m")) << "only a RECEIVING job";
  if (GetParam() == std::string("postgres")) {  // a shared store names the streams ended elsewhere
    EXPECT_EQ(s.KeepReceiving({stopped_id, broken_id}),
              (std::vector<int64_t>{stopped_id, broken_id}));
  }
  EXPECT_FALSE(s.FailReceiving(broken_id, "again", "m")) << "a cancelled one stays cancelled";
  auto claimed = s.ClaimNext("w");
  ASSERT_TRUE(claimed);
  EXPECT_EQ(claimed->id, id) << "the finished stream is the only work, not the broken one";
  EXPECT_FALSE(s.ClaimNext("w"));

  UploadRecord u{"room-a/u1", "room-a", std::string("\0hdr", 4), "/data/u1.part", 0, 0};
  s.PutUpload(u);
  s.PutUpload(u);  // idempotent
  auto got = s.GetUpload("room-a/u1");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->header, std::string("\0hdr", 4));
  EXPECT_EQ(got->job_id, 0);
  NewJob linked = Job("r-up");
  linked.link_upload_id = "room-a/u1";
  int64_t job = s.CreateJob(linked).job.id;
  EXPECT_EQ(s.GetUpload("room-a/u1")->job_id, job);
  EXPECT_EQ(s.ListUploads().size(), 1u);
  s.DeleteUpload("room-a/u1");
  EXPECT_FALSE(s.GetUpload("room-a/u1"));
  EXPECT_EQ(s.RecordingPaths().size(), 2u);
}

TEST_P(StoreContract, ConcurrentClaimsNeverShareAJob) {
  JobStore& s = Store();
  constexpr int kJobs = 60;
  for (int i = 0; i < kJobs; ++i) s.CreateJob(Job("c" + std::to_string(i)));
  std::mutex mu;
  std::vector<int64_t> claimed;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      while (auto j = s.ClaimNext("w" + std::to_string(t))) {
        EXPECT_TRUE(s.Complete(j->id, j->attempt, "{}"));
        std::lock_guard lock(mu);
        claimed.push_back(j->id);
      }
    });
  }
  for (auto& t : threads) t.join();
  std::sort(claimed.begin(), claimed.end());
  EXPECT_EQ(claimed.size(), static_cast<size_t>(kJobs));
  EXPECT_EQ(std::adjacent_find(claimed.begin(), claimed.end()), claimed.end()) << "no duplicates";
}

// Readers on many threads while a writer creates and completes jobs: every job a reader
// was told exists is found, with its labels, and results read back whole.
TEST_P(StoreContract, ConcurrentReadersSeeEveryCommittedJob) {
  JobStore& s = Store();
  constexpr int kJobs = 80;
  std::atomic<int64_t> last_created{0};
  std::atomic<bool> done{false};
  std::atomic<int> errors{0}, reads{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 6; ++t) {
    readers.emplace_back([&] {
      while (!done) {
        const int64_t id = last_created.load();
        if (id == 0) continue;
        auto j = s.GetJob(id);
        if (!j || j->labels.at("camera_set") != "T40x10") ++errors;
        if (s.ListJobs({}, 0, 5).empty()) ++errors;
        if (auto r = s.GetResult(id); r && *r != "{\"ok\":" + std::to_string(id) + "}") {
          ++errors;
        }
        ++reads;
      }
    });
  }
  for (int i = 0; i < kJobs; ++i) {
    CreateOutcome o = s.CreateJob(Job("r" + std::to_string(i)));
    last_created = o.job.id;
    if (auto j = s.ClaimNext("w"))
      s.Complete(j->id, j->attempt, "{\"ok\":" + std::to_string(j->id) + "}");
  }
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_GT(reads.load(), kJobs);
}

// Single-node recovery (SQLite; a shared store leaves recovery to lease expiry): a job the
// crash is blamed on spends its attempt and is failed at the limit; the others get it back.
TEST_P(StoreContract, RecoverySpendsOnlyTheSuspectsAttempts) {
  if (GetParam() != "sqlite") GTEST_SKIP() << "a shared store recovers by lease expiry";
  JobStore& s = Store(/*max_attempts=*/2);
  int64_t poison = s.CreateJob(Job("poison")).job.id;
  int64_t innocent = s.CreateJob(Job("innocent")).job.id;
  auto blamed = [&](int64_t id) { return id == poison; };
  for (int start = 1; start <= 5; ++start) {
    std::optional<JobRecord> c;
    while ((c = s.ClaimNext("w"))) {
    }
    s.RecoverInterrupted(blamed);
  }
  EXPECT_EQ(s.GetJob(poison)->state, JobState::kFailed) << "blamed twice: at the limit";
  EXPECT_NE(s.GetJob(poison)->error_message.find("poison"), std::string::npos);
  auto job = s.GetJob(innocent);
  EXPECT_EQ(job->state, JobState::kQueued) << "five stops that were not its fault";
  auto again = s.ClaimNext("w");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->id, innocent);
  EXPECT_EQ(again->attempt, 1) << "no attempt spent by the stops";
  EXPECT_TRUE(s.Complete(innocent, again->attempt, "{}"));
}

INSTANTIATE_TEST_SUITE_P(Backends, StoreContract, ::testing::Values("sqlite", "postgres"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace mocapnoise::server
