#pragma once
// One server per data directory with the embedded store: two processes on one SQLite file and
// one spool would hand out the same job ids and sweep each other's uploads. Replicas that
// share a directory use PostgreSQL and take no lock.

#include <string>

namespace mocapnoise::server {

class DataDirLock {
 public:
  // Locks DIR/mocapnoised.lock (flock, released when the process ends, even by SIGKILL).
  // Throws mocapnoise::Error naming the directory and the pid holding it.
  explicit DataDirLock(const std::string& dir);
  ~DataDirLock();
  DataDirLock(const DataDirLock&) = delete;
  DataDirLock& operator=(const DataDirLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace mocapnoise::server
