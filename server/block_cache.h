#pragma once
// Frame-block mappings of ended streams, kept for the next stream instead of unmapped.
//
// The kernel zero-fills a fresh anonymous mapping page by page as a stream first writes it:
// on the 2-core test machine that was ~40 % of the server's CPU while a 124 MB recording
// streamed in (bench/service_latency.py --only stream). A kept mapping is written over instead.
// The trade-off: up to capacity_bytes stay with the process while no stream runs, for at most
// max_idle (Trim, or the next Map, gives older ones back).
//
// Invariants: held_bytes() <= capacity_bytes(); a mapping belongs to one owner at a time; a
// mapping outliving its cache is unmapped, never kept.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace mocapnoise::server {

inline constexpr size_t kHugePageBytes = size_t{2} << 20;

// A fresh read-write mapping of `bytes` (a multiple of kHugePageBytes) at a huge-page-aligned
// address, marked for transparent huge pages; unmapped when the last pointer goes. Throws
// std::bad_alloc when the system refuses it.
std::shared_ptr<void> MapHugePageBlock(size_t bytes);

class BlockCache {
 public:
  BlockCache(uint64_t capacity_bytes, std::chrono::milliseconds max_idle);
  ~BlockCache();
  BlockCache(const BlockCache&) = delete;
  BlockCache& operator=(const BlockCache&) = delete;

  // As MapHugePageBlock, but a kept mapping of that size when there is one; its contents are
  // then an earlier owner's values, not zeros. When the last pointer goes the mapping comes
  // back here, or is unmapped if that would pass capacity_bytes.
  std::shared_ptr<void> Map(size_t bytes);
  // Unmaps the mappings kept longer than max_idle.
  void Trim();

  uint64_t held_bytes() const;
  uint64_t capacity_bytes() const;

 private:
  struct State;
  std::shared_ptr<State> state_;  // shared with the deleters of the mappings handed out
};

}  // namespace mocapnoise::server
