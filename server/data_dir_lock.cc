#include "data_dir_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "mocapnoise/error.h"

namespace mocapnoise::server {

DataDirLock::DataDirLock(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "mocapnoised.lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (fd_ < 0) {
    throw Error("cannot open " + path + ": " + std::strerror(errno));
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {};
    const ssize_t n = ::pread(fd_, pid, sizeof pid - 1, 0);
    ::close(fd_);
    fd_ = -1;
    throw Error("another mocapnoised" +
                (n > 0 ? " (pid " + std::string(pid, size_t(n)) + ")" : "") +
                " uses the data directory " + dir +
                "; give each server its own --data-dir, or let replicas share one through a "
                "PostgreSQL --store");
  }
  const std::string pid = std::to_string(::getpid());
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] ssize_t w = ::pwrite(fd_, pid.data(), pid.size(), 0);
  }
}

DataDirLock::~DataDirLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace mocapnoise::server
