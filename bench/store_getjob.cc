// GetJob's cost in the SQLite store: SqliteJobStore::GetJob (statements prepared once per
// connection and reused) against the same three SELECTs prepared and finalized on every call,
// as the store did before (issue 18: ~23 % of an idle server's samples were in SQLite's parser).
// Both on the same database in the same run, alternating rounds; prints µs per GetJob and the
// ratio. With MOCAPNOISE_TEST_PG_DSN set (tests/support/pg_cluster.py -- store_getjob), the
// same for PgJobStore: its prepared statements against exec_params of the same SQL, each call
// in a transaction as the store runs it.
// Usage: store_getjob [CALLS_PER_ROUND] (default 20000)

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <pqxx/pqxx>
#include <string>
#include <vector>

#include "store/pg_job_store.h"
#include "store/sqlite_job_store.h"

namespace {

using mocapnoise::server::JobState;
using mocapnoise::server::NewJob;
using mocapnoise::server::PgJobStore;
using mocapnoise::server::SqliteJobStore;
using Clock = std::chrono::steady_clock;

// The reads of one GetJob (row, labels, check), each statement prepared for this call only.
int64_t UncachedGetJob(sqlite3* db, int64_t id) {
  static const char* const kSql[] = {
      "SELECT id, room, request_id, request_hash, state, attempt, max_attempts, "
      "cancel_requested, progress, stage, error_code, error_message, create_ms, start_ms, "
      "end_ms, recording_path, size_bytes, meta FROM jobs WHERE id = ?",
      "SELECT key, value FROM job_labels WHERE job_id = ?",
      "SELECT job_id, baseline_id, verdict, body, create_ms FROM job_checks WHERE job_id = ?"};
  int64_t bytes = 0;
  for (const char* sql : kSql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK) std::abort();
    sqlite3_bind_int64(s, 1, id);
    while (sqlite3_step(s) == SQLITE_ROW) bytes += sqlite3_column_bytes(s, 1);
    sqlite3_finalize(s);
  }
  return bytes;
}

NewJob BenchJob(const std::string& request_id, int i) {
  NewJob nj;
  nj.job.room = "room-a";
  nj.job.request_id = request_id;
  nj.job.request_hash = "h";
  nj.job.state = JobState::kQueued;
  nj.job.labels = {{"camera_set", "T40x10"}, {"session", "s" + std::to_string(i % 7)}};
  nj.job.meta = std::string(300, 'm');
  return nj;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// PgJobStore::GetJob (prepared statements) against the same three SELECTs with exec_params.
void PgRounds(const std::string& dsn, int calls) {
  PgJobStore store(dsn, "bench");
  std::vector<int64_t> ids;
  const std::string run = std::to_string(::getpid());
  for (int i = 0; i < 200; ++i)
    ids.push_back(store.CreateJob(BenchJob(run + "-" + std::to_string(i), i)).job.id);
  pqxx::connection c(dsn);
  auto uncached = [&](int64_t id) {
    pqxx::work t(c);
    size_t n =
        t.exec_params(
             "SELECT id, room, request_id, request_hash, state, attempt, max_attempts, "
             "cancel_requested, progress, stage, error_code, error_message, create_ms, "
             "start_ms, end_ms, recording_path, size_bytes, meta_hex FROM jobs WHERE id = $1",
             id)
            .size();
    n += t.exec_params("SELECT key, value FROM job_labels WHERE job_id = $1", id).size();
    n += t.exec_params(
              "SELECT job_id, baseline_id, verdict, body_hex, create_ms FROM job_checks "
              "WHERE job_id = $1",
              id)
             .size();
    t.commit();
    return n;
  };
  std::vector<double> cached_us, uncached_us;
  size_t sink = 0;
  for (int round = 0; round < 7; ++round) {
    auto t0 = Clock::now();
    for (int i = 0; i < calls; ++i) sink += store.GetJob(ids[i % ids.size()])->stage.size();
    auto t1 = Clock::now();
    for (int i = 0; i < calls; ++i) sink += uncached(ids[i % ids.size()]);
    auto t2 = Clock::now();
    cached_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / calls);
    uncached_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count() / calls);
  }
  if (sink == 0) std::puts("");
  const double cu = Median(cached_us), uu = Median(uncached_us);
  std::printf("PostgreSQL GetJob, median of 7 rounds of %d calls:\n", calls);
  std::printf("  prepared statements (PgJobStore):     %.1f us\n", cu);
  std::printf("  the same reads with exec_params:      %.1f us\n", uu);
  std::printf("  ratio prepared/exec_params: %.2f\n", cu / uu);
}

}  // namespace

int main(int argc, char** argv) {
  const int calls = argc > 1 ? std::atoi(argv[1]) : 20000;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("mocapnoise-store-getjob-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "jobs.db").string();
  std::vector<double> cached_us, uncached_us;
  {
    SqliteJobStore store(path);
    for (int i = 0; i < 1000; ++i) store.CreateJob(BenchJob("r" + std::to_string(i), i));
    sqlite3* db = nullptr;
    sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr);
    int64_t sink = 0;
    for (int round = 0; round < 7; ++round) {
      auto t0 = Clock::now();
      for (int i = 0; i < calls; ++i) sink += store.GetJob(1 + i % 1000)->stage.size();
      auto t1 = Clock::now();
      for (int i = 0; i < calls; ++i) sink += UncachedGetJob(db, 1 + i % 1000);
      auto t2 = Clock::now();
      cached_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / calls);
      uncached_us.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count() / calls);
    }
    sqlite3_close(db);
    if (sink == -1) std::puts("");  // keeps the reads
  }
  std::filesystem::remove_all(dir);
  const double c = Median(cached_us), u = Median(uncached_us);
  std::printf("GetJob, median of 7 rounds of %d calls:\n", calls);
  std::printf("  prepared once per connection (SqliteJobStore): %.2f us\n", c);
  std::printf("  the same reads prepared on every call:         %.2f us\n", u);
  std::printf("  ratio cached/per-call: %.2f\n", c / u);
  if (const char* dsn = std::getenv("MOCAPNOISE_TEST_PG_DSN")) PgRounds(dsn, calls / 10);
  return 0;
}
