#pragma once
// Memory that calls hold between messages, all calls together: open streams keep their
// positions in memory until they close, so a per-stream limit alone lets a few streams (or
// one room's token) take the machine's memory.
//
// Invariant: held_bytes() <= limit_bytes() at every moment; a reservation that would pass
// the limit is refused whole.

#include <atomic>
#include <cstdint>

namespace mocapnoise::server {

class MemoryBudget {
 public:
  explicit MemoryBudget(uint64_t limit_bytes) : limit_bytes_(limit_bytes) {}

  // False (and nothing reserved) when `bytes` more would pass the limit.
  bool TryReserve(uint64_t bytes);
  void Release(uint64_t bytes);  // of what TryReserve granted

  uint64_t held_bytes() const { return held_bytes_.load(std::memory_order_relaxed); }
  uint64_t limit_bytes() const { return limit_bytes_; }

 private:
  const uint64_t limit_bytes_;
  std::atomic<uint64_t> held_bytes_{0};
};

}  // namespace mocapnoise::server
