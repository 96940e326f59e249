#include "spool_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <utility>
#include <vector>

namespace mocapnoise::server {

namespace {

constexpr size_t kDirectAlignBytes = 4096;         // a multiple of any device's block size
constexpr size_t kStagingBytes = size_t{1} << 20;  // one chunk of the upload protocol
constexpr uint64_t kWritebackBytes = uint64_t{8} << 20;

// fsync of a directory makes a rename in it durable.
int SyncDirectory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  const int rc = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return rc;
}

std::system_error OpenError(const std::string& path, const char* what) {
  return std::system_error(errno, std::generic_category(), std::string(what) + " " + path);
}

}  // namespace

void SpoolFile::FreeAligned::operator()(char* p) const { std::free(p); }

SpoolFile::SpoolFile(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}

SpoolFile::SpoolFile(SpoolFile&& o) noexcept { *this = std::move(o); }

SpoolFile& SpoolFile::operator=(SpoolFile&& o) noexcept {
  if (this != &o) {
    Close();
    fd_ = std::exchange(o.fd_, -1);
    path_ = std::move(o.path_);
    size_bytes_ = o.size_bytes_;
    writeback_from_ = o.writeback_from_;
    direct_ = o.direct_;
    staging_ = std::move(o.staging_);
  }
  return *this;
}

SpoolFile::~SpoolFile() { Close(); }

void SpoolFile::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

SpoolFile SpoolFile::Create(const std::string& path) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_DIRECT, 0640);
  const bool direct = fd >= 0;
  if (fd < 0 && errno == EINVAL) {  // tmpfs and some others refuse O_DIRECT
    fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  }
  if (fd < 0) throw OpenError(path, "cannot create the spool file");
  SpoolFile f(fd, path);
  f.direct_ = direct;
  return f;
}

SpoolFile SpoolFile::Resume(const std::string& path,
                            const std::function<void(const char*, size_t)>& each_block) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (fd < 0) throw OpenError(path, "cannot reopen the spool file");
  SpoolFile f(fd, path);
  std::vector<char> buf(kStagingBytes);
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw OpenError(path, "cannot read the spool file");
    if (n == 0) break;
    each_block(buf.data(), static_cast<size_t>(n));
    f.size_bytes_ += static_cast<uint64_t>(n);
  }
  f.writeback_from_ = f.size_bytes_;
  return f;  // resumed files stay buffered: rare, and their end is seldom aligned
}

void SpoolFile::StopDirect() {
  if (!direct_) return;
  const int flags = ::fcntl(fd_, F_GETFL);
  if (flags >= 0) ::fcntl(fd_, F_SETFL, flags & ~O_DIRECT);
  direct_ = false;
  staging_.reset();
}

int SpoolFile::Append(const char* data, size_t n) {
  while (n > 0) {
    const bool aligned = size_bytes_ % kDirectAlignBytes == 0 && n >= kDirectAlignBytes;
    if (direct_ && !aligned) StopDirect();  // an unaligned tail: buffered from here on
    ssize_t w;
    if (direct_) {
      if (!staging_) {
        staging_.reset(static_cast<char*>(std::aligned_alloc(kDirectAlignBytes, kStagingBytes)));
        if (!staging_) return ENOMEM;
      }
      const size_t m = std::min(n, kStagingBytes) / kDirectAlignBytes * kDirectAlignBytes;
      std::memcpy(staging_.get(), data, m);
      w = ::write(fd_, staging_.get(), m);
      if (w < 0 && errno == EINVAL) {  // the file system took the flag but not the write
        StopDirect();
        continue;
      }
    } else {
      w = ::write(fd_, data, n);
    }
    if (w < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data += w;
    n -= static_cast<size_t>(w);
    size_bytes_ += static_cast<uint64_t>(w);
  }
  if (!direct_ && size_bytes_ - writeback_from_ >= kWritebackBytes) {
    ::sync_file_range(fd_, static_cast<off_t>(writeback_from_),
                      static_cast<off_t>(size_bytes_ - writeback_from_), SYNC_FILE_RANGE_WRITE);
    writeback_from_ = size_bytes_;
  }
  return 0;
}

int SpoolFile::Patch(uint64_t offset, const void* data, size_t n) {
  StopDirect();  // a few bytes at an unaligned offset
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::pwrite(fd_, p, n, static_cast<off_t>(offset));
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) return errno;
    p += w;
    n -= static_cast<size_t>(w);
    offset += static_cast<uint64_t>(w);
  }
  return 0;
}

int SpoolFile::Truncate(uint64_t size_bytes) {
  if (::ftruncate(fd_, static_cast<off_t>(size_bytes)) != 0) return errno;
  // ftruncate leaves the file offset where the failed write ended: the next append would
  // leave a hole of zeros.
  if (::lseek(fd_, static_cast<off_t>(size_bytes), SEEK_SET) < 0) return errno;
  size_bytes_ = size_bytes;
  writeback_from_ = std::min(writeback_from_, size_bytes);
  return 0;
}

int SpoolFile::Commit(const std::string& final_path) {
  if (::fsync(fd_) != 0) return errno;
  Close();
  std::error_code ec;
  std::filesystem::rename(path_, final_path, ec);
  if (ec) return ec.value();
  const std::filesystem::path from_dir = std::filesystem::path(path_).parent_path();
  const std::filesystem::path to_dir = std::filesystem::path(final_path).parent_path();
  if (int rc = SyncDirectory(to_dir); rc != 0) return rc;
  if (from_dir != to_dir) return SyncDirectory(from_dir);
  return 0;
}

}  // namespace mocapnoise::server
