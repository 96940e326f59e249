#include "frame_blocks.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <string>
#include <type_traits>

#include "block_cache.h"
#include "error_status.h"
#include "frames_file.h"
#include "memory_budget.h"

namespace mocapnoise::server {

namespace {
constexpr size_t kTargetBlockBytes = size_t{8} << 20;
constexpr size_t kDirectAlignBytes = 4096;

// The smallest block that is whole frames and whole 4 KiB pages both as doubles and as
// float32, repeated up to ~8 MiB of doubles.
uint64_t FramesPerBlock(size_t values_per_frame) {
  const size_t f32_frame_bytes = values_per_frame * sizeof(float);
  const size_t unit_frames = std::lcm(f32_frame_bytes, kDirectAlignBytes) / f32_frame_bytes;
  const size_t unit_bytes = unit_frames * values_per_frame * sizeof(double);
  const size_t units = std::max<size_t>(1, kTargetBlockBytes / unit_bytes);
  return units * unit_frames;
}

// Copies n values, converting (float -> double is exact; double -> float only for values
// that AllExactFloat found exact).
template <typename From, typename To>
void CopyValues(const From* from, size_t n, To* to) {
  if constexpr (std::is_same_v<From, To>) {
    std::memcpy(to, from, n * sizeof(To));
  } else {
    std::copy(from, from + n, to);
  }
}

}  // namespace

FrameBlocks::FrameBlocks(size_t markers, MemoryBudget* budget, BlockCache* cache)
    : values_per_frame_(3 * markers),
      frames_per_block_(FramesPerBlock(3 * markers)),
      mapped_bytes_((block_bytes() + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes),
      f32_bytes_(std::min(mapped_bytes_, (block_bytes() / 2 + kHugePageBytes - 1) / kHugePageBytes *
                                             kHugePageBytes)),
      budget_(budget),
      cache_(cache) {}

FrameBlocks::~FrameBlocks() { Clear(); }

void FrameBlocks::Clear() {
  std::lock_guard lock(mu_);
  blocks_.clear();
  frames_ = 0;
  if (budget_) budget_->Release(charged_bytes_);
  charged_bytes_ = 0;
}

void FrameBlocks::Charge(uint64_t bytes) {
  if (budget_ && !budget_->TryReserve(bytes)) {
    throw OverLimit("open streams hold " + std::to_string(budget_->held_bytes() >> 20) +
                    " MiB of positions together, and this stream's next " +
                    std::to_string(bytes >> 20) + " MiB block would pass the server's limit of " +
                    std::to_string(budget_->limit_bytes() >> 20) +
                    " MiB (--max-streams-mb); close a stream or stream again later");
  }
  charged_bytes_ += budget_ ? bytes : 0;
}

void FrameBlocks::Append(const double* values, uint64_t frames) { AppendValues(values, frames); }
void FrameBlocks::Append(const float* values, uint64_t frames) { AppendValues(values, frames); }

// A block is charged for the pages it will touch: the float32 half of its mapping while it
// holds float32, all of it once it holds doubles (three 32 MiB float32 streams are 96 MiB, not
// the 192 MiB their doubles would be).
void FrameBlocks::MapNewBlock(bool f32) {
  Charge(f32 ? f32_bytes_ : mapped_bytes_);
  std::shared_ptr<void> block = Map();
  std::lock_guard lock(mu_);
  blocks_.push_back({std::move(block), f32});
}

std::shared_ptr<void> FrameBlocks::Map() const {
  return cache_ ? cache_->Map(mapped_bytes_) : MapHugePageBlock(mapped_bytes_);
}

// A float32 block that is to take a value no float32 holds becomes a new block of doubles
// (Views taken before keep the old one).
void FrameBlocks::Widen(size_t block, uint64_t frames_in_block) {
  Charge(mapped_bytes_ - f32_bytes_);
  std::shared_ptr<void> wide = Map();
  CopyValues(static_cast<const float*>(blocks_[block].values.get()),
             frames_in_block * values_per_frame_, static_cast<double*>(wide.get()));
  std::lock_guard lock(mu_);
  blocks_[block] = {std::move(wide), false};
}

template <typename T>
void FrameBlocks::AppendValues(const T* values, uint64_t frames) {
  uint64_t stored = frames_;  // only this thread changes frames_ and the blocks' values
  while (frames > 0) {
    const uint64_t in_block = stored % frames_per_block_;
    const size_t b = stored / frames_per_block_;
    const uint64_t n = std::min(frames, frames_per_block_ - in_block);
    const size_t count = n * values_per_frame_;
    bool exact = true;  // whether these values are all float32 values
    if constexpr (std::is_same_v<T, double>) exact = AllExactFloat(values, count);
    if (in_block == 0 && b == blocks_.size()) {
      MapNewBlock(exact);
    } else if (blocks_[b].f32 && !exact) {
      Widen(b, in_block);
    }
    void* block = blocks_[b].values.get();
    const size_t at = in_block * values_per_frame_;
    if (blocks_[b].f32) {
      CopyValues(values, count, static_cast<float*>(block) + at);
    } else {
      CopyValues(values, count, static_cast<double*>(block) + at);
    }
    values += count;
    frames -= n;
    stored += n;
  }
  std::lock_guard lock(mu_);  // publishes the copied frames to Snapshot
  frames_ = stored;
}

FrameBlocks::View FrameBlocks::Snapshot() const {
  std::lock_guard lock(mu_);
  View v;
  v.blocks.reserve(blocks_.size());
  for (const OwnBlock& b : blocks_) v.blocks.push_back({b.values, b.f32});
  v.frames_per_block = frames_per_block_;
  v.values_per_frame = values_per_frame_;
  v.frames = frames_;
  return v;
}

const void* FrameBlocks::View::FrameValues(uint64_t f) const {
  const Block& b = BlockOf(f);
  const size_t at = (f % frames_per_block) * values_per_frame;
  return b.f32 ? static_cast<const void*>(static_cast<const float*>(b.values.get()) + at)
               : static_cast<const void*>(static_cast<const double*>(b.values.get()) + at);
}

double FrameBlocks::View::Value(uint64_t f, size_t i) const {
  const void* p = FrameValues(f);
  return BlockOf(f).f32 ? static_cast<const float*>(p)[i] : static_cast<const double*>(p)[i];
}

}  // namespace mocapnoise::server
