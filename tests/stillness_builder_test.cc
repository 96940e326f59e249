// StillnessBuilder: with ReserveFrames the block figures of a track are stored without growing
// (and copying) their arrays block by block, and the figures are the same bit for bit as
// without the reservation; the block medians are those of the sorted blocks.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mocapnoise/static_check.h"

namespace mocapnoise {
namespace {

bool SameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

TEST(StillnessBuilder, ReservedFramesStoreEveryBlockWithoutMovingAndGiveTheSameFigures) {
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 0.02);
    std::uniform_real_distribution<double> u(0, 1);
    const double rates_hz[] = {100.0, 120.0, 240.0, 0.5};
    const double rate_hz = rates_hz[seed % 4];
    const size_t frames = 20000 + size_t(rng() % 30000);
    StillnessBuilder reserved(rate_hz), grown(rate_hz);
    reserved.ReserveFrames(frames);
    const double* first_storage = nullptr;
    double walk = 0;
    for (size_t f = 0; f < frames; ++f) {
      walk += 1e-4 * g(rng);
      const bool valid = u(rng) > (seed % 3 == 0 ? 0.2 : 0.01);
      const double x = walk + g(rng), y = 2 * walk + g(rng), z = g(rng);
      reserved.Add(valid, x, y, z);
      grown.Add(valid, x, y, z);
      if (first_storage == nullptr && !reserved.BlockMedians().empty()) {
        first_storage = reserved.BlockMedians().front().data();
      }
    }
    const TrackStillness a = reserved.Finish(), b = grown.Finish();
    const std::string what = "seed " + std::to_string(seed) + " frames " + std::to_string(frames);
    ASSERT_GE(a.blocks, 2u) << what;
    EXPECT_EQ(reserved.BlockMedians().front().data(), first_storage) << what;
    EXPECT_EQ(a.valid, b.valid) << what;
    EXPECT_EQ(a.blocks, b.blocks) << what;
    EXPECT_TRUE(SameBits(a.displacement, b.displacement)) << what;
    EXPECT_TRUE(SameBits(a.drift_per_s, b.drift_per_s)) << what;
    EXPECT_TRUE(SameBits(a.excursion, b.excursion)) << what;
    ASSERT_EQ(reserved.BlockSpans().size(), grown.BlockSpans().size()) << what;
    EXPECT_EQ(reserved.BlockSpans().back(), grown.BlockSpans().back()) << what;
  }
}

double SortedMedian(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// Each block's median of each axis against sorting the block's valid values, for blocks of 1
// to 20 frames (rates 10 to 200 Hz: the packed median network for 1 to 16 values, and the
// general path above), with invalid frames making every shorter count too, ties and
// infinities.
TEST(StillnessBuilder, BlockMediansAreTheMediansOfTheSortedBlocks) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int frames_per_block = 1; frames_per_block <= 20; ++frames_per_block) {
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      std::mt19937_64 rng(100 * uint64_t(frames_per_block) + seed);
      std::normal_distribution<double> g(0, 1);
      std::uniform_real_distribution<double> u(0, 1);
      const double rate_hz = 10.0 * frames_per_block;
      StillnessBuilder b(rate_hz);
      std::array<std::vector<double>, 3> block;
      std::vector<std::array<double, 3>> expected;
      const size_t blocks = 400;
      for (size_t f = 0; f < blocks * size_t(frames_per_block); ++f) {
        const bool valid = u(rng) > (seed == 1 ? 0.0 : 0.3);
        std::array<double, 3> p = {g(rng), g(rng), g(rng)};
        if (seed == 3) {
          for (double& c : p) c = std::round(2 * c);  // ties
        }
        if (u(rng) < 0.01) p[size_t(rng() % 3)] = u(rng) < 0.5 ? inf : -inf;
        b.Add(valid, p[0], p[1], p[2]);
        if (valid) {
          for (size_t a = 0; a < 3; ++a) block[a].push_back(p[a]);
        }
        if ((f + 1) % size_t(frames_per_block) == 0) {
          if (!block[0].empty()) {
            expected.push_back(
                {SortedMedian(block[0]), SortedMedian(block[1]), SortedMedian(block[2])});
          }
          for (auto& a : block) a.clear();
        }
      }
      b.Finish();
      const std::string what =
          "frames per block " + std::to_string(frames_per_block) + " seed " + std::to_string(seed);
      ASSERT_EQ(b.BlockMedians().size(), expected.size()) << what;
      for (size_t k = 0; k < expected.size(); ++k) {
        for (size_t a = 0; a < 3; ++a) {
          const double got = b.BlockMedians()[k][a], want = expected[k][a];
          ASSERT_TRUE(got == want || (std::isnan(got) && std::isnan(want)))
              << what << " block " << k << " axis " << a << ": " << got << " vs " << want;
        }
      }
    }
  }
}

}  // namespace
}  // namespace mocapnoise
