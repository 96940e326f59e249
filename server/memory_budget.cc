#include "memory_budget.h"

namespace mocapnoise::server {

bool MemoryBudget::TryReserve(uint64_t bytes) {
  uint64_t held = held_bytes_.load(std::memory_order_relaxed);
  do {
    if (bytes > limit_bytes_ || held > limit_bytes_ - bytes) return false;
  } while (!held_bytes_.compare_exchange_weak(held, held + bytes, std::memory_order_relaxed));
  return true;
}

void MemoryBudget::Release(uint64_t bytes) {
  held_bytes_.fetch_sub(bytes, std::memory_order_relaxed);
}

}  // namespace mocapnoise::server
