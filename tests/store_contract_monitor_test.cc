// The JobStore contract of room baselines and job checks (job_store.h), on every backend.

#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "support/store_contract_fixture.h"

namespace mocapnoise::server {
namespace {

using testing_support::PgDsn;
using testing_support::StoreContract;

BaselineRecord Baseline(const std::string& room, const std::string& name,
                        std::vector<int64_t> members) {
  BaselineRecord b;
  b.room = room;
  b.name = name;
  b.member_ids = std::move(members);
  b.selection = "baseline=2026-12, the last 10";
  b.body = std::string("\0\x02\xfe body of ", 11) + room + "/" + name;  // binary round-trips
  return b;
}

CheckRecord Check(int64_t job_id, int64_t baseline_id, const std::string& verdict,
                  const std::string& digest = "") {
  CheckRecord c;
  c.job_id = job_id;
  c.baseline_id = baseline_id;
  c.verdict = verdict;
  c.body = std::string("\0\x03 check ", 9) + std::to_string(job_id);
  if (!digest.empty()) c.body += " of " + digest;  // what FillCheckDigests reads back below
  c.recording_sha256 = digest;
  return c;
}

// The digest inside a body made by Check (the server parses its RoomCheck the same way).
std::string DigestInBody(const CheckRecord& c) {
  const auto of = c.body.find(" of ");
  return of == std::string::npos ? "" : c.body.substr(of + 4);
}

// Ten recordings per family (k and k + 10 are one recording).
std::string Digest(int k, char family = 'a') {
  return std::string(63, family) + std::to_string(k % 10);
}

// Completes `n` new jobs like `job` (request ids prefix0, prefix1, ...), in id order, each with
// check(k, job_id).
std::vector<int64_t> CompleteCheckedJobs(JobStore& s, NewJob job, const std::string& prefix, int n,
                                         const std::function<CheckRecord(int, int64_t)>& check) {
  std::vector<int64_t> jobs;
  for (int k = 0; k < n; ++k) {
    job.job.request_id = prefix + std::to_string(k);
    jobs.push_back(s.CreateJob(job).job.id);
    auto claimed = s.ClaimNext("w");
    EXPECT_TRUE(claimed && claimed->id == jobs.back());
    if (!claimed) return jobs;
    EXPECT_TRUE(s.CompleteChecked(jobs.back(), claimed->attempt, "{}", check(k, jobs.back())));
  }
  return jobs;
}

TEST_P(StoreContract, BaselinesAreNamedOncePerRoomAndKeptPerRoom) {
  JobStore& s = Store();
  auto a1 = s.CreateBaseline(Baseline("room-a", "dec", {3, 4, 9}));
  ASSERT_TRUE(a1);
  EXPECT_GT(a1->id, 0);
  EXPECT_GT(a1->create_ms, 0);
  EXPECT_FALSE(s.CreateBaseline(Baseline("room-a", "dec", {5}))) << "the name is taken";
  auto b1 = s.CreateBaseline(Baseline("room-b", "dec", {7}));
  ASSERT_TRUE(b1) << "names are per room";
  auto a2 = s.CreateBaseline(Baseline("room-a", "jan", {}));
  ASSERT_TRUE(a2);

  auto got = s.GetBaseline("room-a", "dec");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->id, a1->id);
  EXPECT_EQ(got->member_ids, (std::vector<int64_t>{3, 4, 9}));
  EXPECT_EQ(got->selection, "baseline=2026-12, the last 10");
  EXPECT_EQ(got->body, Baseline("room-a", "dec", {}).body);
  EXPECT_EQ(got->create_ms, a1->create_ms);
  EXPECT_EQ(s.GetBaseline("room-b", "dec")->body, Baseline("room-b", "dec", {}).body);
  EXPECT_TRUE(s.GetBaseline("room-b", "jan") == std::nullopt) << "room-a's is not room-b's";
  EXPECT_TRUE(s.GetBaseline("room-c", "dec") == std::nullopt);
  EXPECT_TRUE(s.GetBaseline("room-a", "jan")->member_ids.empty());

  auto room_a = s.ListBaselines("room-a");
  ASSERT_EQ(room_a.size(), 2u);
  EXPECT_EQ(room_a[0].name, "jan") << "newest first";
  EXPECT_EQ(room_a[1].name, "dec");
  EXPECT_EQ(s.ListBaselines("").size(), 3u) << "every room";
  EXPECT_TRUE(s.ListBaselines("room-c").empty());

  EXPECT_FALSE(s.DeleteBaseline("room-b", "jan")) << "not room-b's to delete";
  EXPECT_TRUE(s.DeleteBaseline("room-a", "dec"));
  EXPECT_FALSE(s.DeleteBaseline("room-a", "dec")) << "once";
  EXPECT_TRUE(s.GetBaseline("room-b", "dec")) << "room-b's of the same name stays";
  auto again = s.CreateBaseline(Baseline("room-a", "dec", {11}));
  ASSERT_TRUE(again) << "a deleted name can be used again";
  std::set<int64_t> ids = {a1->id, b1->id, a2->id};
  EXPECT_FALSE(ids.count(again->id)) << "with a new id: old checks never point at it";
}

TEST_P(StoreContract, ACheckIsStoredWithItsResultAndReadWithTheJob) {
  JobStore& s = Store();
  const int64_t baseline = s.CreateBaseline(Baseline("room-a", "dec", {1}))->id;
  std::vector<int64_t> jobs;
  for (const char* r : {"c1", "c2", "c3"}) jobs.push_back(s.CreateJob(Job(r)).job.id);
  const int64_t plain = s.CreateJob(Job("plain")).job.id;
  // Stored in the order 3, 1, 2: ListChecks keeps that order (the EWMA's), not the ids'.
  std::map<int64_t, int> attempts;
  for (int k = 0; k < 4; ++k) {
    auto c = s.ClaimNext("w");
    ASSERT_TRUE(c);
    attempts[c->id] = c->attempt;
  }
  EXPECT_FALSE(
      s.CompleteChecked(jobs[2], attempts[jobs[2]] + 1, "{}", Check(jobs[2], baseline, "alert")))
      << "a superseded attempt writes neither result nor check";
  EXPECT_FALSE(s.GetJob(jobs[2])->check);
  const char* verdicts[] = {"ok", "warn", "alert"};
  for (int k : {2, 0, 1}) {
    EXPECT_TRUE(s.CompleteChecked(jobs[k], attempts[jobs[k]], "{\"k\":" + std::to_string(k) + "}",
                                  Check(jobs[k], baseline, verdicts[k])));
  }
  EXPECT_TRUE(s.Complete(plain, attempts[plain], "{}"));

  for (int k = 0; k < 3; ++k) {
    auto job = s.GetJob(jobs[k]);
    ASSERT_TRUE(job && job->check);
    EXPECT_EQ(job->state, JobState::kSucceeded);
    EXPECT_EQ(*s.GetResult(jobs[k]), "{\"k\":" + std::to_string(k) + "}");
    EXPECT_EQ(job->check->job_id, jobs[k]);
    EXPECT_EQ(job->check->baseline_id, baseline);
    EXPECT_EQ(job->check->verdict, verdicts[k]);
    EXPECT_EQ(job->check->body, Check(jobs[k], baseline, "").body);
    EXPECT_GT(job->check->create_ms, 0);
  }
  EXPECT_FALSE(s.GetJob(plain)->check) << "completed without one";
  int listed = 0;
  for (const JobRecord& j : s.ListJobs({}, 0, 10)) {
    const bool checked = j.id != plain;
    EXPECT_EQ(j.check.has_value(), checked) << "jobs/" << j.id;
    if (checked) {
      EXPECT_EQ(j.check->verdict, s.GetJob(j.id)->check->verdict);
      ++listed;
    }
  }
  EXPECT_EQ(listed, 3);
  auto checks = s.ListChecks(baseline);
  ASSERT_EQ(checks.size(), 3u);
  EXPECT_EQ(checks[0].job_id, jobs[2]);
  EXPECT_EQ(checks[1].job_id, jobs[0]);
  EXPECT_EQ(checks[2].job_id, jobs[1]);
  EXPECT_TRUE(s.ListChecks(baseline + 1000).empty());

  EXPECT_TRUE(s.DeleteBaseline("room-a", "dec"));
  EXPECT_EQ(s.GetJob(jobs[0])->check->verdict, "ok") << "a check stays with its job";
}

// The check the next one continues the EWMA from: the newest stored (not the highest id)
// that was checked, never the job's own earlier one.
TEST_P(StoreContract, TheLatestCheckIsTheNewestStoredThatWasChecked) {
  JobStore& s = Store();
  const int64_t b1 = s.CreateBaseline(Baseline("room-a", "dec", {1}))->id;
  const int64_t b2 = s.CreateBaseline(Baseline("room-a", "jan", {1}))->id;
  EXPECT_FALSE(s.LatestCheck(b1, 0)) << "no check yet";
  std::vector<int64_t> jobs;
  for (const char* r : {"l0", "l1", "l2", "l3"}) jobs.push_back(s.CreateJob(Job(r)).job.id);
  std::map<int64_t, int> attempts;
  for (int k = 0; k < 4; ++k) {
    auto c = s.ClaimNext("w");
    ASSERT_TRUE(c);
    attempts[c->id] = c->attempt;
  }
  const std::pair<int, std::pair<int64_t, const char*>> order[] = {
      {1, {b1, "ok"}}, {0, {b1, "alert"}}, {3, {b1, "not_checked"}}, {2, {b2, "warn"}}};
  for (const auto& [k, check] : order) {
    ASSERT_TRUE(s.CompleteChecked(jobs[k], attempts[jobs[k]], "{}",
                                  Check(jobs[k], check.first, check.second)));
  }
  auto latest = s.LatestCheck(b1, 0);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->job_id, jobs[0]) << "stored after jobs[1], not_checked jobs[3] skipped";
  EXPECT_EQ(latest->verdict, "alert");
  EXPECT_EQ(latest->body, Check(jobs[0], b1, "").body);
  EXPECT_GT(latest->create_ms, 0);
  EXPECT_EQ(s.LatestCheck(b1, jobs[0])->job_id, jobs[1]) << "a job does not continue itself";
  EXPECT_EQ(s.LatestCheck(b1, jobs[1])->job_id, jobs[0]);
  EXPECT_EQ(s.LatestCheck(b2, 0)->job_id, jobs[2]) << "per baseline";
  EXPECT_FALSE(s.LatestCheck(b2, jobs[2]));
  EXPECT_FALSE(s.LatestCheck(b1 + 1000, 0));
}

TEST_P(StoreContract, BaselinesAndChecksSurviveReopening) {
  int64_t job = 0, baseline = 0;
  {
    JobStore& s = Store();
    baseline = s.CreateBaseline(Baseline("room-a", "dec", {1, 2}))->id;
    job = s.CreateJob(Job("r1")).job.id;
    auto c = s.ClaimNext("w");
    ASSERT_TRUE(c);
    ASSERT_TRUE(s.CompleteChecked(job, c->attempt, "{}", Check(job, baseline, "warn")));
  }
  JobStore& reopened = Store();
  auto b = reopened.GetBaseline("room-a", "dec");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->id, baseline);
  EXPECT_EQ(b->member_ids, (std::vector<int64_t>{1, 2}));
  auto j = reopened.GetJob(job);
  ASSERT_TRUE(j && j->check);
  EXPECT_EQ(j->check->verdict, "warn");
  EXPECT_EQ(reopened.ListChecks(baseline).size(), 1u);
}

// The columns of index `name`, in order, as the store created it.
std::vector<std::string> IndexColumns(const std::string& backend, const std::filesystem::path& dir,
                                      const std::string& name) {
  std::vector<std::string> out;
  if (backend == "postgres") {
    pqxx::connection c(PgDsn());
    pqxx::nontransaction n(c);
    for (const auto& row :
         n.exec_params("SELECT a.attname FROM pg_index i JOIN pg_class c ON c.oid = i.indexrelid "
                       "JOIN LATERAL unnest(i.indkey) WITH ORDINALITY AS k(attnum, ord) ON true "
                       "JOIN pg_attribute a ON a.attrelid = i.indrelid AND a.attnum = k.attnum "
                       "WHERE c.relname = $1 ORDER BY k.ord",
                       name)) {
      out.push_back(row[0].as<std::string>());
    }
    return out;
  }
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open((dir / "jobs.db").string().c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  const std::string sql = "SELECT name FROM pragma_index_info('" + name + "') ORDER BY seqno";
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK);
  while (sqlite3_step(st) == SQLITE_ROW) {
    out.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

// The repeat rule's lookup: the oldest stored (not the lowest id) check of a recording against
// one baseline that was checked, never the job's own, by the index on (baseline, digest, seq).
TEST_P(StoreContract, ARecordingsFirstCheckIsFoundByItsDigest) {
  JobStore& s = Store();
  const int64_t b1 = s.CreateBaseline(Baseline("room-a", "dec", {1}))->id;
  const int64_t b2 = s.CreateBaseline(Baseline("room-a", "jan", {1}))->id;
  EXPECT_FALSE(s.FirstCheckOfRecording(b1, Digest(1), 0)) << "no check yet";
  std::vector<int64_t> jobs;
  for (const char* r : {"r0", "r1", "r2", "r3", "r4"}) jobs.push_back(s.CreateJob(Job(r)).job.id);
  std::map<int64_t, int> attempts;
  for (int k = 0; k < 5; ++k) {
    auto c = s.ClaimNext("w");
    ASSERT_TRUE(c);
    attempts[c->id] = c->attempt;
  }
  struct Stored {
    int k;
    int64_t baseline;
    const char* verdict;
    std::string digest;
  };
  const Stored order[] = {{3, b1, "not_checked", Digest(1)},
                          {2, b1, "ok", Digest(1)},
                          {0, b1, "alert", Digest(1)},
                          {1, b2, "ok", Digest(2)},
                          {4, b1, "ok", ""}};
  for (const Stored& o : order) {
    ASSERT_TRUE(s.CompleteChecked(jobs[o.k], attempts[jobs[o.k]], "{}",
                                  Check(jobs[o.k], o.baseline, o.verdict, o.digest)));
  }
  auto first = s.FirstCheckOfRecording(b1, Digest(1), 0);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->job_id, jobs[2]) << "stored before jobs[0]; not_checked jobs[3] skipped";
  EXPECT_EQ(first->verdict, "ok");
  EXPECT_EQ(first->recording_sha256, Digest(1));
  EXPECT_EQ(first->body, Check(jobs[2], b1, "", Digest(1)).body);
  EXPECT_GT(first->create_ms, 0);
  EXPECT_EQ(s.FirstCheckOfRecording(b1, Digest(1), jobs[2])->job_id, jobs[0]) << "not itself";
  EXPECT_FALSE(s.FirstCheckOfRecording(b1, Digest(2), 0)) << "jobs[1] was checked against b2";
  EXPECT_EQ(s.FirstCheckOfRecording(b2, Digest(2), 0)->job_id, jobs[1]);
  EXPECT_FALSE(s.FirstCheckOfRecording(b2, Digest(2), jobs[1]));
  EXPECT_FALSE(s.FirstCheckOfRecording(b1, "", 0)) << "no digest is no recording";
  EXPECT_FALSE(s.FirstCheckOfRecording(b1, Digest(3), 0));
  EXPECT_FALSE(s.FirstCheckOfRecording(b1 + 1000, Digest(1), 0));
  EXPECT_EQ(s.GetJob(jobs[0])->check->recording_sha256, Digest(1)) << "read with the job";
  EXPECT_EQ(s.GetJob(jobs[4])->check->recording_sha256, "");
  for (const CheckRecord& c : s.ListChecks(b1)) EXPECT_EQ(c.recording_sha256, DigestInBody(c));

  // Among many checks of other recordings (and later ones of the same): still the first.
  const std::vector<int64_t> more =
      CompleteCheckedJobs(s, Job("x"), "more", 300, [&](int k, int64_t id) {
        return Check(id, k % 3 ? b1 : b2, k % 7 ? "ok" : "not_checked", Digest(k, 'b'));
      });
  EXPECT_EQ(s.FirstCheckOfRecording(b1, Digest(1), 0)->job_id, jobs[2]);
  for (int k = 0; k < 30; ++k) {  // each recording against each baseline: its first checked
    const int64_t b = k < 15 ? b1 : b2;
    int64_t want = 0;
    for (int m = 0; m < 300 && !want; ++m) {
      if ((m % 3 ? b1 : b2) == b && m % 7 && m % 10 == k % 10) want = more[m];
    }
    auto got = s.FirstCheckOfRecording(b, Digest(k, 'b'), 0);
    ASSERT_EQ(got.has_value(), want != 0) << k;
    if (got) {
      EXPECT_EQ(got->job_id, want) << k;
    }
  }
  EXPECT_EQ(IndexColumns(GetParam(), dir_, "job_checks_recording"),
            (std::vector<std::string>{"baseline_id", "recording_sha256", "seq"}))
      << "one indexed read, however many checks the baseline has";
}

// A store whose checks were stored before the digest had its column: opening it adds the
// column and its index, FillCheckDigests fills the old rows from their bodies once, and the
// lookup then finds them.
TEST_P(StoreContract, AStoreFromBeforeTheCheckDigestsIsMigrated) {
  int64_t baseline = 0;
  std::vector<int64_t> old_jobs;
  {
    JobStore& s = Store();
    baseline = s.CreateBaseline(Baseline("room-a", "dec", {1}))->id;
    old_jobs = CompleteCheckedJobs(s, Job("x"), "old", 6, [&](int k, int64_t id) {
      return Check(id, baseline, k == 5 ? "not_checked" : "warn", k == 5 ? "" : Digest(k % 2));
    });
  }
  store_.reset();
  if (GetParam() == "postgres") {
    pqxx::connection c(PgDsn());
    pqxx::work t(c);
    t.exec("DROP INDEX job_checks_recording");
    t.exec("ALTER TABLE job_checks DROP COLUMN recording_sha256");
    t.exec("DELETE FROM schema_migrations WHERE version >= 3");
    t.commit();
  } else {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "jobs.db").string().c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "DROP INDEX job_checks_recording; "
                           "ALTER TABLE job_checks DROP COLUMN recording_sha256;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  EXPECT_TRUE(IndexColumns(GetParam(), dir_, "job_checks_recording").empty()) << "the old shape";
  JobStore& s = Store();
  EXPECT_EQ(IndexColumns(GetParam(), dir_, "job_checks_recording"),
            (std::vector<std::string>{"baseline_id", "recording_sha256", "seq"}));
  EXPECT_EQ(s.GetJob(old_jobs[0])->check->verdict, "warn") << "the old checks are kept";
  EXPECT_EQ(s.GetJob(old_jobs[0])->check->recording_sha256, "") << "not known yet";
  EXPECT_FALSE(s.FirstCheckOfRecording(baseline, Digest(0), 0));
  std::vector<int64_t> seen;
  EXPECT_EQ(s.FillCheckDigests([&](const CheckRecord& c) {
    seen.push_back(c.job_id);
    return DigestInBody(c);
  }),
            6);
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(seen, old_jobs) << "each old check once, the not_checked one too";
  EXPECT_EQ(s.FillCheckDigests([](const CheckRecord&) { return std::string("x"); }), 0)
      << "filled once";
  EXPECT_EQ(s.FirstCheckOfRecording(baseline, Digest(0), 0)->job_id, old_jobs[0]);
  EXPECT_EQ(s.FirstCheckOfRecording(baseline, Digest(1), old_jobs[1])->job_id, old_jobs[3]);
  EXPECT_EQ(s.GetJob(old_jobs[5])->check->recording_sha256, "");
  const std::vector<int64_t> fresh = CompleteCheckedJobs(
      s, Job("x"), "new", 1, [&](int, int64_t id) { return Check(id, baseline, "ok", Digest(7)); });
  EXPECT_EQ(s.FirstCheckOfRecording(baseline, Digest(7), 0)->job_id, fresh[0]);
  EXPECT_EQ(s.FillCheckDigests([](const CheckRecord&) { return std::string("x"); }), 0)
      << "a check stored now has its digest";
}

// A data dir (or database) made before baselines existed: opening it adds their tables and
// keeps every job.
TEST_P(StoreContract, AStoreFromBeforeBaselinesIsMigrated) {
  int64_t old_job = 0;
  {
    JobStore& s = Store();
    old_job = s.CreateJob(Job("old")).job.id;
    auto c = s.ClaimNext("w");
    ASSERT_TRUE(c);
    ASSERT_TRUE(s.Complete(old_job, c->attempt, "{\"old\":true}"));
  }
  store_.reset();
  if (GetParam() == "postgres") {
    pqxx::connection c(PgDsn());
    pqxx::work t(c);
    t.exec("DROP TABLE job_checks");
    t.exec("DROP TABLE baselines");
    t.exec("DELETE FROM schema_migrations WHERE version >= 2");
    t.commit();
  } else {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((dir_ / "jobs.db").string().c_str(), &db), SQLITE_OK);
    ASSERT_EQ(
        sqlite3_exec(db, "DROP TABLE job_checks; DROP TABLE baselines;", nullptr, nullptr, nullptr),
        SQLITE_OK);
    sqlite3_close(db);
  }
  JobStore& s = Store();
  EXPECT_EQ(*s.GetResult(old_job), "{\"old\":true}");
  EXPECT_FALSE(s.GetJob(old_job)->check);
  auto b = s.CreateBaseline(Baseline("room-a", "dec", {old_job}));
  ASSERT_TRUE(b);
  const int64_t job = s.CreateJob(Job("new")).job.id;
  auto c = s.ClaimNext("w");
  ASSERT_TRUE(c);
  ASSERT_TRUE(s.CompleteChecked(job, c->attempt, "{}", Check(job, b->id, "ok")));
  EXPECT_EQ(s.GetJob(job)->check->verdict, "ok");
}

}  // namespace
}  // namespace mocapnoise::server
