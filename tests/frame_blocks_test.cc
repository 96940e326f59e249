// FrameBlocks and the frames file: every bit a stream sent comes back, whatever the batch
// sizes and marker counts, while the estimator reads concurrently; both file versions read.

#include "frame_blocks.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include "error_status.h"
#include "frames_file.h"
#include "memory_budget.h"
#include "mocapnoise/api/heap_tuning.h"
#include "mocapnoise/error.h"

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
    EXPECT_TRUE(SameBits(first.Snapshot().Frame(first.frames_per_block())[0], v[0]));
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
    std::vector<double> v(b.frames_per_block() * 3, 1.5);
    for (int i = 0; i < 12; ++i) b.Append(v.data(), b.frames_per_block());  // 96 MiB
    EXPECT_GT(RssMib() - before, 80) << "the blocks were not touched";
  }
  EXPECT_LT(RssMib() - before, 16) << "destroyed blocks stayed resident";
}

TEST(FrameBlocks, BlocksAreWholeFramesAndWholePages) {
  for (size_t markers : {1, 2, 3, 5, 7, 37, 64, 333, 999, 1000}) {
    FrameBlocks b(markers);
    EXPECT_EQ(b.block_bytes() % 4096, 0u) << markers;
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
        ASSERT_TRUE(SameBits(v.Frame(f)[i], all[f * 3 * markers + i]))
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
        ASSERT_TRUE(SameBits(v.Frame(f)[i], all[f * 3 * markers + i]))
            << "seed " << seed << " frame " << f;
      }
    }
    EXPECT_TRUE(std::isnan(v.Frame(7 / (3 * markers))[7 % (3 * markers)]));  // value 7: NaN
  }
}

// The estimator's thread snapshots while the stream's call appends: every snapshot is a
// prefix of what was sent, bit for bit.
TEST(FrameBlocks, ConcurrentSnapshotsSeeAConsistentPrefix) {
  std::mt19937_64 rng(5);
  const size_t markers = 3;
  FrameBlocks b(markers);
  const uint64_t frames = 4 * b.frames_per_block() + 123;
  const std::vector<double> all = Positions(rng, frames, markers);
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, snapshots{0};
  std::thread reader([&] {
    uint64_t last = 0;
    while (!stop) {
      const FrameBlocks::View v = b.Snapshot();
      if (v.frames < last) ++bad;
      last = v.frames;
      for (uint64_t f = v.frames > 50 ? v.frames - 50 : 0; f < v.frames; ++f) {
        if (!SameBits(v.Frame(f)[0], all[f * 3 * markers])) ++bad;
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

class FramesFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() /
             ("frames_file_test." + std::to_string(::getpid()) + ".mnframes"))
                .string();
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
};

TEST_F(FramesFileTest, Version2RoundTripsEveryBit) {
  std::mt19937_64 rng(9);
  const std::vector<std::string> markers = {"LASI", "RASI", "with space"};
  const uint64_t frames = 5000;
  const std::vector<double> all = Positions(rng, frames, markers.size());
  uint64_t count_at = 0;
  std::string bytes = FramesFileHead(markers, 119.88, 0, &count_at);
  EXPECT_EQ(bytes.size() % 4096, 0u);
  std::memcpy(bytes.data() + count_at, &frames, sizeof frames);  // as the stream's close does
  bytes.append(reinterpret_cast<const char*>(all.data()), all.size() * sizeof(double));
  std::ofstream(path_, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));

  Recording rec = ReadFramesFile(path_);
  ASSERT_EQ(rec.frames, frames);
  EXPECT_EQ(rec.rate_hz, 119.88);
  ASSERT_EQ(rec.markers.size(), 3u);
  EXPECT_EQ(rec.markers[2].label, "with space");
  for (uint64_t f = 0; f < frames; ++f) {
    for (size_t k = 0; k < 3; ++k) {
      const double* p = all.data() + (f * 3 + k) * 3;
      ASSERT_TRUE(SameBits(rec.markers[k].x[f], p[0]) && SameBits(rec.markers[k].y[f], p[1]) &&
                  SameBits(rec.markers[k].z[f], p[2]))
          << "frame " << f << " marker " << k;
      EXPECT_EQ(rec.markers[k].valid(f),
                std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
    }
  }
}

TEST_F(FramesFileTest, Version1FilesAreStillRead) {
  std::string bytes = "MNFRAMES";
  auto put = [&](auto v) { bytes.append(reinterpret_cast<const char*>(&v), sizeof v); };
  put(uint32_t{1});
  put(100.0);
  put(uint32_t{1});
  put(uint32_t{1});
  bytes += "A";
  put(uint64_t{4});
  for (int i = 0; i < 12; ++i) put(0.5 * i);
  std::ofstream(path_, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  Recording rec = ReadFramesFile(path_);
  ASSERT_EQ(rec.frames, 4u);
  EXPECT_EQ(rec.markers[0].z[3], 0.5 * 11);
}

TEST_F(FramesFileTest, ATruncatedFileNamesTheByte) {
  uint64_t count_at = 0;
  std::string bytes = FramesFileHead({"A"}, 100.0, 0, &count_at);
  const uint64_t frames = 10;
  std::memcpy(bytes.data() + count_at, &frames, sizeof frames);
  bytes.append(9 * 24, '\0');  // one frame short
  std::ofstream(path_, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  try {
    ReadFramesFile(path_);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path_);
    EXPECT_EQ(e.position().kind, FilePosition::Kind::kByte);
    EXPECT_NE(std::string(e.what()).find("10 frames"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mocapnoise::server
