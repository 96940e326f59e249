#pragma once
// Which job a crash was the fault of. A job's attempts count its own failures only: a server
// killed from outside (SIGKILL, a deploy, the OOM killer) or crashing on an RPC thread
// re-queues its running jobs without spending their attempts. A fatal signal on an analysis
// thread records that job in DATA_DIR/crash-blame before the process dies; start-up recovery
// reads it (poison-job guard) and removes it.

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

// Test hook: a job whose file name equals the environment variable
// MOCAPNOISED_TEST_CRASH_ON_FILE aborts the process on its analysis thread (a poison job).
void MaybeCrashForTest(const std::string& file_name);

}  // namespace mocapnoise::server
