#pragma once
// The benchmarks' synthetic noise: a 64-bit LCG (Knuth's MMIX constants) and Box-Muller, fast
// and the same on every machine, so a figure is measured on the same data each time.

#include <cmath>
#include <cstdint>

class BenchRng {
 public:
  explicit BenchRng(uint64_t seed) : s_(seed) {}
  // Uniform in (0, 1): never 0, so log() is finite.
  double Uniform() {
    s_ = s_ * 6364136223846793005ull + 1442695040888963407ull;
    return (double(s_ >> 11) + 0.5) * 0x1.0p-53;
  }
  // Standard normal (Box-Muller, one of the pair).
  double Normal() {
    const double radius = std::sqrt(-2 * std::log(Uniform()));
    return radius * std::cos(6.283185307179586 * Uniform());
  }

 private:
  uint64_t s_;
};
