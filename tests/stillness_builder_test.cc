// StillnessBuilder::ReserveFrames: the block figures of a track are stored without growing
// (and copying) their arrays block by block, and the figures are the same bit for bit as
// without the reservation.

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>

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

}  // namespace
}  // namespace mocapnoise
