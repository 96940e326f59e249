#pragma once
// Which job a crash was the fault of. A job's attempts count its own failures only: a server
// killed from outside (SIGKILL, a deploy, the OOM killer) or crashing on an RPC thread
// re-queues its running jobs without spending their attempts. A fatal signal on an analysis
// thread records that job in DATA_DIR/crash-blame before the process dies; start-up recovery
// reads it (poison-job guard) and removes it.

#include <chrono>
#include <cstdint>
#include <set>
#include <string>

namespace mocapnoise::server {

struct CrashSuspects {
  bool all_running = false;  // the crash was on an analysis thread of unknown job
  std::set<int64_t> jobs;
  bool Suspects(int64_t job_id) const { return all_running || jobs.count(job_id) > 0; }
};

// Installs handlers for SIGSEGV, SIGBUS, SIGFPE, SIGILL and SIGABRT that write the blame and
// then die of the signal as before.
void InstallCrashBlame(const std::string& path);

// The job this (worker) thread analyses; 0 when none. Set by the worker pool.
void SetCurrentJob(int64_t job_id);

// Reads and removes the blame file of an earlier run.
CrashSuspects TakeCrashSuspects(const std::string& path);

// A shared store (PostgreSQL) outlives any one replica, and another replica rescues a dead
// one's expired leases, so each process writes its own blame file, DIR/<node> (node: the
// `host:pid` that its leases name). A file names only jobs that process ran, so old files never
// blame a later attempt elsewhere; SweepBlameFiles removes those older than `max_age`.
std::string BlameFileFor(const std::string& dir, const std::string& node);
// Reads a blame file and leaves it; a missing file blames nothing (a kill from outside).
CrashSuspects ReadCrashSuspects(const std::string& path);
void SweepBlameFiles(const std::string& dir, std::chrono::hours max_age);

// Test hook: a job whose file name equals the environment variable
// MOCAPNOISED_TEST_CRASH_ON_FILE aborts the process on its analysis thread (a poison job).
void MaybeCrashForTest(const std::string& file_name);

}  // namespace mocapnoise::server
