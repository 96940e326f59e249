#include "frame_blocks.h"

#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <numeric>

namespace mocapnoise::server {

namespace {
constexpr size_t kTargetBlockBytes = size_t{8} << 20;
constexpr size_t kDirectAlignBytes = 4096;
constexpr size_t kHugePageBytes = size_t{2} << 20;

// The smallest block that is both whole frames and whole 4 KiB pages, repeated up to ~8 MiB.
uint64_t FramesPerBlock(size_t doubles_per_frame) {
  const size_t frame_bytes = doubles_per_frame * sizeof(double);
  const size_t unit_bytes = std::lcm(frame_bytes, kDirectAlignBytes);
  const size_t units = std::max<size_t>(1, kTargetBlockBytes / unit_bytes);
  return units * unit_bytes / frame_bytes;
}
}  // namespace

void FrameBlocks::FreeBlock::operator()(double* p) const { std::free(p); }

FrameBlocks::FrameBlocks(size_t markers)
    : doubles_per_frame_(3 * markers), frames_per_block_(FramesPerBlock(3 * markers)) {}

void FrameBlocks::Append(const double* values, uint64_t frames) {
  uint64_t stored = frames_;  // only this thread changes frames_
  while (frames > 0) {
    const uint64_t in_block = stored % frames_per_block_;
    if (in_block == 0 && stored / frames_per_block_ == blocks_.size()) {
      // Size rounded up to whole huge pages so aligned_alloc's contract holds.
      const size_t bytes = (block_bytes() + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
      auto* block = static_cast<double*>(std::aligned_alloc(kHugePageBytes, bytes));
      if (!block) throw std::bad_alloc();
      ::madvise(block, bytes, MADV_HUGEPAGE);  // fewer, cheaper first-touch faults
      std::lock_guard lock(mu_);
      blocks_.emplace_back(block);
    }
    const uint64_t n = std::min(frames, frames_per_block_ - in_block);
    double* dst = blocks_[stored / frames_per_block_].get() + in_block * doubles_per_frame_;
    std::memcpy(dst, values, n * doubles_per_frame_ * sizeof(double));
    values += n * doubles_per_frame_;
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
  for (const auto& b : blocks_) v.blocks.push_back(b.get());
  v.frames_per_block = frames_per_block_;
  v.doubles_per_frame = doubles_per_frame_;
  v.frames = frames_;
  return v;
}

}  // namespace mocapnoise::server
