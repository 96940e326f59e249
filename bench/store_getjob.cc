// GetJob's cost in the SQLite store: SqliteJobStore::GetJob (statements prepared once per
// connection and reused) against the same three SELECTs prepared and finalized on every call,
// as the store did before (issue 18: ~23 % of an idle server's samples were in SQLite's parser).
// Both on the same database in the same run, alternating rounds; prints µs per GetJob and the
// ratio. Usage: store_getjob [CALLS_PER_ROUND] (default 20000)

#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "store/sqlite_job_store.h"

namespace {

using mocapnoise::server::JobState;
using mocapnoise::server::NewJob;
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
    for (int i = 0; i < 1000; ++i) {
      NewJob nj;
      nj.job.room = "room-a";
      nj.job.request_id = "r" + std::to_string(i);
      nj.job.request_hash = "h";
      nj.job.state = JobState::kQueued;
      nj.job.labels = {{"camera_set", "T40x10"}, {"session", "s" + std::to_string(i % 7)}};
      nj.job.meta = std::string(300, 'm');
      store.CreateJob(nj);
    }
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
  std::sort(cached_us.begin(), cached_us.end());
  std::sort(uncached_us.begin(), uncached_us.end());
  const double c = cached_us[cached_us.size() / 2], u = uncached_us[uncached_us.size() / 2];
  std::printf("GetJob, median of 7 rounds of %d calls:\n", calls);
  std::printf("  prepared once per connection (SqliteJobStore): %.2f us\n", c);
  std::printf("  the same reads prepared on every call:         %.2f us\n", u);
  std::printf("  ratio cached/per-call: %.2f\n", c / u);
  return 0;
}
