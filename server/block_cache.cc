#include "block_cache.h"

#include <sys/mman.h>

#include <mutex>
#include <new>
#include <vector>

namespace mocapnoise::server {

namespace {

using Clock = std::chrono::steady_clock;

// Over-maps by one huge page and unmaps the unaligned ends. Pages are only faulted in (and
// zeroed) when written.
void* MapAligned(size_t bytes) {
  const size_t span = bytes + kHugePageBytes;
  void* p = ::mmap(nullptr, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  char* base = static_cast<char*>(p);
  const size_t head =
      (kHugePageBytes - reinterpret_cast<uintptr_t>(base) % kHugePageBytes) % kHugePageBytes;
  if (head > 0) ::munmap(base, head);
  char* block = base + head;
  if (span - head > bytes) ::munmap(block + bytes, span - head - bytes);
  ::madvise(block, bytes, MADV_HUGEPAGE);  // fewer, cheaper first-touch faults
  return block;
}

}  // namespace

std::shared_ptr<void> MapHugePageBlock(size_t bytes) {
  return {MapAligned(bytes), [bytes](void* p) { ::munmap(p, bytes); }};
}

struct BlockCache::State {
  State(uint64_t capacity, std::chrono::milliseconds idle)
      : capacity_bytes(capacity), max_idle(idle) {}
  struct Kept {
    void* at;
    size_t bytes;
    Clock::time_point since;
  };
  const uint64_t capacity_bytes;
  const std::chrono::milliseconds max_idle;
  std::mutex mu;
  std::vector<Kept> kept;   // under mu, oldest first
  uint64_t held_bytes = 0;  // under mu
  bool cache_gone = false;  // under mu: the BlockCache was destroyed

  // Unmaps what has been kept longer than max_idle (the caller holds mu).
  void DropIdle(Clock::time_point now) {
    size_t n = 0;
    while (n < kept.size() && now - kept[n].since > max_idle) {
      ::munmap(kept[n].at, kept[n].bytes);
      held_bytes -= kept[n].bytes;
      ++n;
    }
    kept.erase(kept.begin(), kept.begin() + static_cast<ptrdiff_t>(n));
  }
};

BlockCache::BlockCache(uint64_t capacity_bytes, std::chrono::milliseconds max_idle)
    : state_(std::make_shared<State>(capacity_bytes, max_idle)) {}

// Mappings still handed out keep state_ alive through their deleters, and are unmapped when
// they come back.
BlockCache::~BlockCache() {
  std::lock_guard lock(state_->mu);
  for (const State::Kept& k : state_->kept) ::munmap(k.at, k.bytes);
  state_->kept.clear();
  state_->held_bytes = 0;
  state_->cache_gone = true;
}

std::shared_ptr<void> BlockCache::Map(size_t bytes) {
  void* at = nullptr;
  {
    std::lock_guard lock(state_->mu);
    state_->DropIdle(Clock::now());
    // The newest of that size: the likeliest to still be resident in the CPU's caches.
    for (size_t i = state_->kept.size(); i-- > 0;) {
      if (state_->kept[i].bytes == bytes) {
        at = state_->kept[i].at;
        state_->held_bytes -= bytes;
        state_->kept.erase(state_->kept.begin() + static_cast<ptrdiff_t>(i));
        break;
      }
    }
  }
  if (at == nullptr) at = MapAligned(bytes);
  return {at, [state = state_, bytes](void* p) {
            std::lock_guard lock(state->mu);
            const Clock::time_point now = Clock::now();
            state->DropIdle(now);
            if (state->cache_gone || state->held_bytes + bytes > state->capacity_bytes) {
              ::munmap(p, bytes);
              return;
            }
            state->kept.push_back({p, bytes, now});
            state->held_bytes += bytes;
          }};
}

void BlockCache::Trim() {
  std::lock_guard lock(state_->mu);
  state_->DropIdle(Clock::now());
}

uint64_t BlockCache::held_bytes() const {
  std::lock_guard lock(state_->mu);
  return state_->held_bytes;
}

uint64_t BlockCache::capacity_bytes() const { return state_->capacity_bytes; }

}  // namespace mocapnoise::server
