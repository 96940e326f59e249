// BlockCache: mappings of ended streams come back for the next one, within the capacity and
// for max_idle at most; a stream given a kept block sees only its own frames.

#include "block_cache.h"

#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

#include "frame_blocks.h"

namespace mocapnoise::server {
namespace {

constexpr size_t kBlock = 4 * kHugePageBytes;

TEST(BlockCache, AGivenBackMappingIsReusedAndCountedWhileKept) {
  BlockCache cache(2 * kBlock, std::chrono::seconds(60));
  void* first = nullptr;
  {
    std::shared_ptr<void> a = cache.Map(kBlock);
    first = a.get();
    EXPECT_EQ(reinterpret_cast<uintptr_t>(first) % kHugePageBytes, 0u);
    std::memset(a.get(), 0x5a, kBlock);  // writable, all of it
    EXPECT_EQ(cache.held_bytes(), 0u);
  }
  EXPECT_EQ(cache.held_bytes(), kBlock);
  std::shared_ptr<void> b = cache.Map(kBlock);
  EXPECT_EQ(b.get(), first);
  EXPECT_EQ(cache.held_bytes(), 0u);
  // Another size is a fresh mapping, not the kept one cut to fit.
  std::shared_ptr<void> c = cache.Map(kHugePageBytes);
  EXPECT_NE(c.get(), first);
}

TEST(BlockCache, KeepsNoMoreThanItsCapacity) {
  BlockCache cache(2 * kBlock, std::chrono::seconds(60));
  {
    std::vector<std::shared_ptr<void>> out;
    for (int i = 0; i < 5; ++i) out.push_back(cache.Map(kBlock));
  }
  EXPECT_EQ(cache.held_bytes(), 2 * kBlock);
  BlockCache none(0, std::chrono::seconds(60));
  none.Map(kBlock).reset();
  EXPECT_EQ(none.held_bytes(), 0u);
}

TEST(BlockCache, ReleasesWhatStayedUnusedLongerThanMaxIdle) {
  BlockCache cache(8 * kBlock, std::chrono::seconds(1));
  cache.Map(kBlock).reset();
  cache.Trim();
  EXPECT_EQ(cache.held_bytes(), kBlock);  // younger than a second
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  cache.Trim();
  EXPECT_EQ(cache.held_bytes(), 0u);
  // The next Map drops idle ones too (a server whose timer has not run yet).
  cache.Map(kBlock).reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  std::shared_ptr<void> other = cache.Map(kHugePageBytes);
  EXPECT_EQ(cache.held_bytes(), 0u);
}

TEST(BlockCache, AMappingOutlivingItsCacheIsUnmappedWhenItGoes) {
  std::shared_ptr<void> out;
  {
    BlockCache cache(4 * kBlock, std::chrono::seconds(60));
    cache.Map(kBlock).reset();
    out = cache.Map(kBlock);
    std::memset(out.get(), 1, kBlock);
  }
  std::memset(out.get(), 2, kBlock);  // still mapped and ours (ASan would see otherwise)
  out.reset();
}

// A kept block holds the earlier stream's values past the frames a new stream appends: none
// of them may show through a View, a widened block or a block's frames.
TEST(BlockCache, AStreamOnKeptBlocksSeesOnlyItsOwnFrames) {
  BlockCache cache(uint64_t{256} << 20, std::chrono::seconds(60));
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (size_t markers : {1, 2, 5}) {
    uint64_t per_block = 0;
    {
      FrameBlocks old(markers, nullptr, &cache);
      per_block = old.frames_per_block();
      std::vector<double> big(3 * markers * (2 * per_block + 17), 1e300);  // not float32
      old.Append(big.data(), big.size() / (3 * markers));
    }
    ASSERT_GT(cache.held_bytes(), 0u);
    FrameBlocks blocks(markers, nullptr, &cache);
    std::vector<double> sent;
    // float32 values, then (widening the second block) doubles, in uneven batches.
    for (uint64_t done = 0; done < per_block + per_block / 2;) {
      const uint64_t n = std::min<uint64_t>(1 + rng() % 5000, per_block + per_block / 2 - done);
      std::vector<float> f(3 * markers * n);
      for (float& x : f) x = static_cast<float>(1000 * noise(rng));
      blocks.Append(f.data(), n);
      sent.insert(sent.end(), f.begin(), f.end());
      done += n;
    }
    std::vector<double> d(3 * markers * 100);
    for (double& x : d) x = 1000 * noise(rng);  // not float32 values
    blocks.Append(d.data(), 100);
    sent.insert(sent.end(), d.begin(), d.end());
    const FrameBlocks::View v = blocks.Snapshot();
    ASSERT_EQ(v.frames * 3 * markers, sent.size());
    for (uint64_t f = 0; f < v.frames; ++f) {
      for (size_t i = 0; i < 3 * markers; ++i) {
        ASSERT_EQ(std::bit_cast<uint64_t>(v.Value(f, i)),
                  std::bit_cast<uint64_t>(sent[f * 3 * markers + i]))
            << markers << " markers, frame " << f << " value " << i;
      }
    }
  }
}

}  // namespace
}  // namespace mocapnoise::server
