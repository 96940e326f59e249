#pragma once
// Internal: a regular file mapped read-only, read front to back. The page cache is used in
// place (no copy, no buffer to fault in), and ranges the reader is done with can be released
// from this process's resident set while the rest is decoded.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace mocapnoise::util {

class MappedFile {
 public:
  // nullopt when `path` is no non-empty regular file that can be mapped (the caller falls
  // back to reading it, which reports why).
  static std::optional<MappedFile> Open(const std::string& path);
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile(MappedFile&& o) noexcept;
  MappedFile& operator=(MappedFile&&) = delete;
  ~MappedFile();

  std::span<const uint8_t> bytes() const { return {data_, size_}; }
  // Drops the whole pages inside [offset, offset + count) from the resident set; reading them
  // again maps them again from the page cache.
  void Release(uint64_t offset, uint64_t count) const;

 private:
  MappedFile(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace mocapnoise::util
