#pragma once
// A recording being received: bytes appended in order, made durable and renamed into place
// when complete. Plain POSIX; no gRPC.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace mocapnoise::server {

class SpoolFile {
 public:
  // Creates `path` (truncating it). Throws std::system_error naming the path.
  static SpoolFile Create(const std::string& path);
  // Opens an existing `path` to append after its bytes, calling `each_block` on them first
  // (to hash them again). Throws std::system_error naming the path.
  static SpoolFile Resume(const std::string& path,
                          const std::function<void(const char*, size_t)>& each_block);

  SpoolFile() = default;
  SpoolFile(SpoolFile&& o) noexcept;
  SpoolFile& operator=(SpoolFile&& o) noexcept;
  ~SpoolFile();

  bool is_open() const { return fd_ >= 0; }
  uint64_t size_bytes() const { return size_bytes_; }
  // Whether the next aligned block would bypass the page cache (for tests and metrics).
  bool writes_direct() const { return direct_; }

  // Appends all `n` bytes; returns 0, or the errno of the write that failed (ENOSPC/EDQUOT:
  // the disk is full). Whole 4 KiB blocks at aligned offsets bypass the page cache (O_DIRECT)
  // where the file system allows it: on virtual machines filling fresh page-cache pages costs
  // more CPU than the network and hash together (measured: 0.30 s of kernel time for 124 MB
  // buffered, 0.03 s direct), and an upload then does not evict the cache the analyses use.
  // Anything else is written through the page cache with writeback started early, so the
  // final fsync finds little left to do.
  int Append(const char* data, size_t n);

  // Overwrites `n` bytes at `offset` (inside what was appended), e.g. a count in a head
  // written before the count was known. Returns 0 or the errno. Later appends are buffered.
  int Patch(uint64_t offset, const void* data, size_t n);

  // Cuts the file back to `size_bytes` (what was committed before a write that failed part
  // way, e.g. on a full disk). Returns 0 or the errno.
  int Truncate(uint64_t size_bytes);

  // fsyncs the file, closes it, renames it to `final_path` and fsyncs both directories.
  // Returns 0 or the errno of the step that failed (the file is then still at its path).
  int Commit(const std::string& final_path);

  void Close();

 private:
  explicit SpoolFile(int fd, std::string path);
  void StopDirect();

  int fd_ = -1;
  std::string path_;
  uint64_t size_bytes_ = 0;
  uint64_t writeback_from_ = 0;  // buffered bytes before it were handed to writeback
  bool direct_ = false;          // fd_ has O_DIRECT set
  struct FreeAligned {
    void operator()(char* p) const;
  };
  std::unique_ptr<char, FreeAligned> staging_;  // aligned copy for O_DIRECT writes
};

}  // namespace mocapnoise::server
