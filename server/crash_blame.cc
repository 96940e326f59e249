#include "crash_blame.h"

#include <fcntl.h>
#include <signal.h>  // NOLINT(modernize-deprecated-headers): POSIX sigaction, not <csignal>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "thread_priority.h"

namespace mocapnoise::server {

namespace {

thread_local int64_t current_job = 0;
int blame_fd = -1;

// Async-signal-safe: a decimal number and a newline with one write.
void WriteLine(int64_t id) {
  char buf[24];
  int n = sizeof buf;
  buf[--n] = '\n';
  if (id == 0) {
    buf[--n] = '*';
  } else {
    for (; id > 0 && n > 0; id /= 10) buf[--n] = static_cast<char>('0' + id % 10);
  }
  [[maybe_unused]] ssize_t w = ::write(blame_fd, buf + n, sizeof buf - n);
}

void OnFatalSignal(int sig) {
  if (blame_fd >= 0) {
    if (current_job != 0) {
      WriteLine(current_job);
    } else {
      // A thread an analysis started (its channels) runs at the analysis nice value.
      errno = 0;
      const int nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)));
      if (errno == 0 && nice == static_cast<int>(ThreadRole::kAnalysis)) WriteLine(0);
    }
  }
  ::raise(sig);  // SA_RESETHAND: the default action now (core dump, exit status)
}

}  // namespace

void InstallCrashBlame(const std::string& path) {
  blame_fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  struct sigaction sa {};
  sa.sa_handler = OnFatalSignal;
  sa.sa_flags = SA_RESETHAND | SA_NODEFER;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::sigaction(sig, &sa, nullptr);
}

void SetCurrentJob(int64_t job_id) { current_job = job_id; }

CrashSuspects ReadCrashSuspects(const std::string& path) {
  CrashSuspects out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line == "*") {
      out.all_running = true;
    } else if (!line.empty()) {
      char* end = nullptr;
      const long long id = std::strtoll(line.c_str(), &end, 10);
      if (end && *end == '\0' && id > 0) out.jobs.insert(id);
    }
  }
  return out;
}

CrashSuspects TakeCrashSuspects(const std::string& path) {
  CrashSuspects out = ReadCrashSuspects(path);
  std::error_code ec;
  std::filesystem::remove(path, ec);
  return out;
}

std::string BlameFileFor(const std::string& dir, const std::string& node) {
  std::string name = node;
  std::replace(name.begin(), name.end(), '/', '_');  // a file name, whatever the host is called
  return (std::filesystem::path(dir) / name).string();
}

void SweepBlameFiles(const std::string& dir, std::chrono::hours max_age) {
  std::error_code ec;
  const auto cutoff = std::filesystem::file_time_type::clock::now() - max_age;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    std::error_code stat_ec;
    if (entry.is_regular_file(stat_ec) && entry.last_write_time(stat_ec) < cutoff && !stat_ec) {
      std::filesystem::remove(entry.path(), stat_ec);
    }
  }
}

void MaybeCrashForTest(const std::string& file_name) {
  static const char* poison = std::getenv("MOCAPNOISED_TEST_CRASH_ON_FILE");
  if (poison && *poison && file_name == poison) std::abort();
}

}  // namespace mocapnoise::server
