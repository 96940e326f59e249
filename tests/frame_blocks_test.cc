// FrameBlocks: every bit a stream sent comes back, whatever the batch sizes and marker counts,
// while the estimator reads concurrently (the frames file: frames_file_test.cc).

#include "frame_blocks.h"

#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include "error_status.h"
#include "memory_budget.h"
#include "mocapnoise/api/heap_tuning.h"

namespace mocapnoise::server {
namespace {

std::vector<double> Positions(std::mt19937_64& rng, uint64_t frames, size_t markers) {
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> v(frames * 3 * markers);
  for (size_t i = 0; i < v.size(); ++i) v[i] = 1000.0 * (i % 3) + noise(rng);
  if (v.size() > 10) v[7] = std::numeric_limits<double>::quiet_NaN();  // an occluded sample
  return v;
}

bool SameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

TEST(FrameBlocks, ABudgetIsChargedPerBlockRefusesPastItsLimitAndIsCreditedOnDestruction) {
  MemoryBudget budget(uint64_t{20} << 20);
  std::mt19937_64 rng(7);
  {
    FrameBlocks first(1, &budget);
    const std::vector<double> v = Positions(rng, first.frames_per_block(), 1);
    first.Append(v.data(), first.frames_per_block());  // one block: 8 MiB
    first.Append(v.data(), first.frames_per_block());  // two: 16 MiB
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20);
    FrameBlocks second(1, &budget);
    EXPECT_THROW(second.Append(v.data(), 1), OverLimit);  // 8 MiB more would be 24 > 20
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20) << "a refused block is not charged";
    EXPECT_EQ(second.Snapshot().frames, 0u);
    EXPECT_EQ(first.Snapshot().frames, 2 * first.frames_per_block());
    EXPECT_TRUE(SameBits(first.Snapshot().Value(first.frames_per_block(), 0), v[0]));
  }
  EXPECT_EQ(budget.held_bytes(), 0u);
  EXPECT_FALSE(budget.TryReserve(uint64_t{21} << 20));
  EXPECT_TRUE(budget.TryReserve(uint64_t{20} << 20));
  EXPECT_FALSE(budget.TryReserve(1));
}

// VmRSS of this process, MiB.
double RssMib() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1;
}

// With the server's heap settings (blocks under 32 MiB from the heap, trimmed only past 256 MiB
// free), heap-allocated blocks stayed resident after their stream closed.
TEST(FrameBlocks, DestroyedBlocksGoBackToTheSystemUnderTheServersHeapSettings) {
  api::TuneHeapForLargeMessages();
  const double before = RssMib();
  {
    FrameBlocks b(1);
    std::vector<double> v(b.frames_per_block() * 3, 0.1);  // no float32: held as doubles
    for (int i = 0; i < 12; ++i) b.Append(v.data(), b.frames_per_block());  // 96 MiB
    EXPECT_GT(RssMib() - before, 80) << "the blocks were not touched";
  }
  EXPECT_LT(RssMib() - before, 16) << "destroyed blocks stayed resident";
}

TEST(FrameBlocks, BlocksAreWholeFramesAndWholePages) {
  for (size_t markers : {1, 2, 3, 5, 7, 37, 64, 333, 999, 1000}) {
    FrameBlocks b(markers);
    EXPECT_EQ(b.block_bytes() % 4096, 0u) << markers;
    EXPECT_EQ(b.block_bytes() / 2 % 4096, 0u) << markers << ": as float32 (frames_file.h)";
    EXPECT_EQ(b.block_bytes() % (24 * markers), 0u) << markers;
    EXPECT_GE(b.frames_per_block(), 1u);
  }
}

TEST(FrameBlocks, SnapshotsReturnExactlyTheAppendedFrames) {
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    std::mt19937_64 rng(seed);
    const size_t markers = 1 + rng() % 9;
    FrameBlocks b(markers);
    const uint64_t frames = b.frames_per_block() * (1 + rng() % 3) + rng() % 5000;
    const std::vector<double> all = Positions(rng, frames, markers);
    uint64_t done = 0;
    while (done < frames) {
      const uint64_t n = std::min<uint64_t>(frames - done, 1 + rng() % 9000);
      b.Append(all.data() + done * 3 * markers, n);
      done += n;
    }
    const FrameBlocks::View v = b.Snapshot();
    ASSERT_EQ(v.frames, frames);
    for (uint64_t f = 0; f < frames; ++f) {
      for (size_t i = 0; i < 3 * markers; ++i) {
        ASSERT_TRUE(SameBits(v.Value(f, i), all[f * 3 * markers + i]))
            << "seed " << seed << " frame " << f;
      }
    }
  }
}

// Float32 batches (FrameBatch.positions_mm_f32) are stored as the doubles they are exactly,
// NaN occlusions included, between double batches of the same stream.
TEST(FrameBlocks, FloatAppendsStoreTheExactDoubleOfEachValue) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed);
    const size_t markers = 1 + rng() % 5;
    FrameBlocks b(markers);
    const uint64_t frames = b.frames_per_block() + rng() % 20000;
    std::vector<double> all = Positions(rng, frames, markers);
    uint64_t done = 0;
    while (done < frames) {
      const uint64_t n = std::min<uint64_t>(frames - done, 1 + rng() % 9000);
      double* d = all.data() + done * 3 * markers;
      if (rng() % 2 == 0) {
        std::vector<float> f(d, d + n * 3 * markers);
        for (size_t i = 0; i < f.size(); ++i) d[i] = static_cast<double>(f[i]);  // expected
        b.Append(f.data(), n);
      } else {
        b.Append(static_cast<const double*>(d), n);
      }
      done += n;
    }
    const FrameBlocks::View v = b.Snapshot();
    ASSERT_EQ(v.frames, frames);
    for (uint64_t f = 0; f < frames; ++f) {
      for (size_t i = 0; i < 3 * markers; ++i) {
        ASSERT_TRUE(SameBits(v.Value(f, i), all[f * 3 * markers + i]))
            << "seed " << seed << " frame " << f;
      }
    }
    EXPECT_TRUE(std::isnan(v.Value(7 / (3 * markers), 7 % (3 * markers))));  // value 7: NaN
  }
}

// The estimator's thread snapshots while the stream's call appends: every snapshot is a
// prefix of what was sent, bit for bit, also across a block's widening to doubles.
TEST(FrameBlocks, ConcurrentSnapshotsSeeAConsistentPrefix) {
  std::mt19937_64 rng(5);
  const size_t markers = 3;
  FrameBlocks b(markers);
  const uint64_t frames = 4 * b.frames_per_block() + 123;
  // float32 values, with a value no float32 holds every ~7 batches: part-full float32 blocks
  // are widened to doubles while snapshots read them.
  std::vector<double> all = Positions(rng, frames, markers);
  for (double& x : all) x = static_cast<float>(x);
  for (uint64_t f = 5000; f < frames; f += 777 * 7) {
    all[f * 3 * markers] = std::nextafter(all[f * 3 * markers], 1e9);
  }
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, snapshots{0};
  std::thread reader([&] {
    uint64_t last = 0;
    while (!stop) {
      const FrameBlocks::View v = b.Snapshot();
      if (v.frames < last) ++bad;
      last = v.frames;
      for (uint64_t f = v.frames > 50 ? v.frames - 50 : 0; f < v.frames; ++f) {
        if (!SameBits(v.Value(f, 0), all[f * 3 * markers])) ++bad;
      }
      ++snapshots;
    }
  });
  // On a loaded machine the reader may start only after the last Append: wait for its first
  // snapshot, so that snapshots are taken while frames are appended.
  while (snapshots.load() == 0) std::this_thread::yield();
  for (uint64_t done = 0; done < frames;) {
    const uint64_t n = std::min<uint64_t>(frames - done, 777);
    b.Append(all.data() + done * 3 * markers, n);
    done += n;
  }
  stop = true;
  reader.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(snapshots.load(), 0);
}

// Float32 values stay float32 (half the memory) until a value no float32 holds arrives: its
// block becomes doubles from then on; a View taken before keeps what it saw.
TEST(FrameBlocks, ABlockIsFloat32UntilAValueNeedsADoubleAndEarlierViewsStayIntact) {
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    std::mt19937_64 rng(seed);
    const size_t markers = 1 + rng() % 4;
    const size_t per_frame = 3 * markers;
    FrameBlocks b(markers);
    std::vector<double> all = Positions(rng, b.frames_per_block() + 5000, markers);
    for (double& x : all) x = static_cast<float>(x);
    const uint64_t first = 1 + rng() % 3000;
    b.Append(all.data(), first);  // exact doubles: stored as float32
    const FrameBlocks::View before = b.Snapshot();
    ASSERT_TRUE(before.BlockOf(0).f32);
    all[first * per_frame + 1] = 0.1;  // not a float32
    b.Append(all.data() + first * per_frame, 10);
    const FrameBlocks::View after = b.Snapshot();
    EXPECT_FALSE(after.BlockOf(0).f32);
    // The next block starts as float32 again.
    const uint64_t rest = b.frames_per_block() + 5000 - first - 10;
    b.Append(all.data() + (first + 10) * per_frame, rest);
    const FrameBlocks::View last = b.Snapshot();
    EXPECT_TRUE(last.BlockOf(b.frames_per_block()).f32);
    for (uint64_t f = 0; f < last.frames; ++f) {
      for (size_t i = 0; i < per_frame; ++i) {
        const double want = all[f * per_frame + i];
        ASSERT_TRUE(SameBits(last.Value(f, i), want)) << "seed " << seed << " frame " << f;
        ASSERT_TRUE(f >= before.frames || SameBits(before.Value(f, i), want));
        ASSERT_TRUE(f >= after.frames || SameBits(after.Value(f, i), want));
      }
    }
  }
}

// Memory: a block of float32 values touches half the pages a block of doubles does.
TEST(FrameBlocks, Float32BlocksTakeHalfTheMemory) {
  api::TuneHeapForLargeMessages();
  auto grown_mib = [](double fill) {
    const double before = RssMib();
    FrameBlocks b(1);
    std::vector<double> v(b.frames_per_block() * 3, fill);
    for (int i = 0; i < 12; ++i) b.Append(v.data(), b.frames_per_block());
    return RssMib() - before;
  };
  const double wide = grown_mib(0.1), narrow = grown_mib(0.5);  // 0.5 is a float32
  EXPECT_GT(wide, 80) << "12 blocks of doubles: 96 MiB";
  EXPECT_LT(narrow, 0.6 * wide) << "as float32: 48 MiB";
}

// The budget is charged for the pages a block touches: half for float32, the rest when a
// double widens it; Clear credits all of it at once (a refused stream gives its memory back
// before gRPC deletes its call). Three float32 streams fit where three of doubles would not.
TEST(FrameBlocks, Float32BlocksAreChargedHalfWideningChargesTheRestAndClearCreditsAll) {
  MemoryBudget budget(uint64_t{16} << 20);
  {
    FrameBlocks a(1, &budget), b(1, &budget), c(1, &budget), w(1, &budget);
    const uint64_t n = a.frames_per_block();
    const std::vector<double> exact(n * 3, 0.5);  // a float32 value
    std::mt19937_64 rng(3);
    const std::vector<double> wide = Positions(rng, 2, 1);  // no float32 holds these
    a.Append(exact.data(), n);
    b.Append(exact.data(), n);
    c.Append(exact.data(), n);
    EXPECT_EQ(budget.held_bytes(), uint64_t{12} << 20) << "three float32 blocks: 3 x 4 MiB";
    w.Append(exact.data(), 1);
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20);
    EXPECT_THROW(w.Append(wide.data(), 1), OverLimit) << "widening needs 4 MiB more: 20 > 16";
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20) << "a refused widening is not charged";
    EXPECT_EQ(w.Snapshot().frames, 1u);
    c.Clear();
    EXPECT_EQ(budget.held_bytes(), uint64_t{12} << 20);
    EXPECT_EQ(c.Snapshot().frames, 0u);
    w.Append(wide.data(), 1);  // now granted: w's block holds doubles (8 MiB)
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20);
    const FrameBlocks::View wv = w.Snapshot();
    ASSERT_EQ(wv.frames, 2u);
    EXPECT_EQ(wv.Value(0, 0), 0.5);
    EXPECT_TRUE(SameBits(wv.Value(1, 0), wide[0]));
    const FrameBlocks::View bv = b.Snapshot();
    b.Clear();  // a View taken before keeps its block
    EXPECT_EQ(budget.held_bytes(), uint64_t{12} << 20);
    EXPECT_EQ(bv.frames, n);
    EXPECT_EQ(bv.Value(n - 1, 2), 0.5);
    c.Append(exact.data(), 2);  // a cleared FrameBlocks takes frames again
    EXPECT_EQ(budget.held_bytes(), uint64_t{16} << 20);
    EXPECT_EQ(c.Snapshot().frames, 2u);
  }
  EXPECT_EQ(budget.held_bytes(), 0u);
}

}  // namespace
}  // namespace mocapnoise::server
