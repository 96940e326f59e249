#pragma once
// Space held back in a file of the data directory and given back when a store write finds the
// disk full: the job that is finishing can still record its result or its failure, and the
// server reports the full disk instead of leaving jobs RUNNING. Refilled when space returns.

#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>

#include "store/job_store.h"

namespace mocapnoise::server {

// Bytes an unprivileged writer may still use on the file system holding `dir`; nullopt when
// it cannot be told.
std::optional<uint64_t> FreeDiskBytes(const std::string& dir);

class DiskReserve {
 public:
  // Creates (or tops up) `path` to `bytes`; smaller, or empty, when the space is not there.
  DiskReserve(std::string path, uint64_t bytes);
  // Deletes the file; true when it held bytes (a retry of the failed write may now succeed).
  bool Release();
  // Re-creates the file if it was released and the disk has room for it again plus `margin`.
  void Refill(uint64_t margin);

 private:
  void Fill();
  std::mutex mu_;
  std::string path_;
  uint64_t bytes_;
  bool held_ = false;
};

// Runs a store write; when it fails for a full disk and `free_space` gives space back
// (DiskReserve::Release), runs it once more.
template <typename Write>
auto RetryIfDiskFull(const std::function<bool()>& free_space, Write write) {
  try {
    return write();
  } catch (const StoreError& e) {
    if (!IsDiskFull(e) || !free_space || !free_space()) throw;
    return write();
  }
}

}  // namespace mocapnoise::server
