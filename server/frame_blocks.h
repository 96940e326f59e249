#pragma once
// Frames of an open stream in memory: frame-major positions (per frame, per marker, x, y, z in
// mm) in fixed blocks that are each a whole number of frames and of 4 KiB, held as float32
// while every value of the block is exactly one (a C3D's are: half the memory, half the page
// faults) and as doubles from the first value that is not.
//
// Invariants: appending never changes a frame already stored, and a View taken under the lock
// keeps its blocks alive (a block widened to doubles later is a new block), so a View's frames
// stay valid and unchanged while it lives; every block but the last is full, and a full block
// is a multiple of 4 KiB (as float32 and as doubles) at a 2 MiB-aligned address (O_DIRECT-ready,
// transparent huge pages). Nothing reads a block past the frames appended to it (a block from
// a BlockCache holds an earlier stream's values there).

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace mocapnoise::server {

class BlockCache;
class MemoryBudget;

class FrameBlocks {
 public:
  // `budget` (optional, outlives this) is charged for each block as it is mapped (at its
  // size as float32 or as doubles, and the difference when it is widened) and credited by
  // Clear or when this is destroyed; a charge it refuses makes Append throw OverLimit.
  // `cache` (optional, outlives this) supplies the blocks' mappings and takes them back.
  explicit FrameBlocks(size_t markers, MemoryBudget* budget = nullptr, BlockCache* cache = nullptr);
  ~FrameBlocks();
  FrameBlocks(const FrameBlocks&) = delete;
  FrameBlocks& operator=(const FrameBlocks&) = delete;

  size_t values_per_frame() const { return values_per_frame_; }
  uint64_t frames_per_block() const { return frames_per_block_; }
  // A full block's bytes as doubles (twice its bytes as float32).
  size_t block_bytes() const { return frames_per_block_ * values_per_frame_ * sizeof(double); }

  // Appends `frames` whole frames. One appender at a time (the stream's call). Throws
  // OverLimit when the budget refuses a new block (the frames stored so far stay).
  void Append(const double* values, uint64_t frames);
  // The same from float32 values (stored as they are, or widened to the doubles they are).
  void Append(const float* values, uint64_t frames);

  struct Block {
    std::shared_ptr<const void> values;  // float or double, by f32
    bool f32 = true;
  };
  // The frames stored when it was taken.
  struct View {
    std::vector<Block> blocks;
    uint64_t frames_per_block = 0;
    size_t values_per_frame = 0;
    uint64_t frames = 0;
    const Block& BlockOf(uint64_t f) const { return blocks[f / frames_per_block]; }
    // The values of frame f on (to the end of its block): float* or double*, by BlockOf(f).f32.
    const void* FrameValues(uint64_t f) const;
    double Value(uint64_t f, size_t i) const;  // value i of frame f
  };
  View Snapshot() const;

  // Drops every frame and credits the budget at once (a stream that ended in an error gives
  // its memory back before its call is gone; Views taken before keep their blocks alive).
  void Clear();

 private:
  template <typename T>
  void AppendValues(const T* values, uint64_t frames);
  void MapNewBlock(bool f32);
  std::shared_ptr<void> Map() const;  // a block's mapping, from cache_ when there is one
  void Charge(uint64_t bytes);        // throws OverLimit
  void Widen(size_t block, uint64_t frames_in_block);

  const size_t values_per_frame_;
  const uint64_t frames_per_block_;
  const size_t mapped_bytes_;   // of each block: whole huge pages, room for doubles
  const size_t f32_bytes_;      // the huge pages of a block that holds float32
  MemoryBudget* const budget_;  // may be null
  BlockCache* const cache_;     // may be null
  uint64_t charged_bytes_ = 0;  // to budget_
  mutable std::mutex mu_;       // blocks_ (the vector and its entries) and frames_ against Snapshot
  // Mapped on their own (not from the heap), so a closed stream's memory goes back to the
  // system (or to cache_) at once instead of staying in a fragmented heap. The appender
  // writes their values.
  struct OwnBlock {
    std::shared_ptr<void> values;
    bool f32 = true;
  };
  std::vector<OwnBlock> blocks_;
  uint64_t frames_ = 0;
};

}  // namespace mocapnoise::server
