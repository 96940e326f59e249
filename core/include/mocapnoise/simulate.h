#pragma once
// Synthetic static-marker recordings with known noise coefficients (docs/method.md §5):
// Kasdin-Walter fractional differencing for flicker FM/PM, cumulative sums for random walk,
// differenced white noise for violet, AR(1) for Gauss-Markov, sinusoids with a uniform random
// phase, and drift. Reproducible from a seed on any standard library (own splitmix64 + Box-Muller
// generator).

#include <cstdint>
#include <string>
#include <vector>

#include "mocapnoise/model.h"
#include "mocapnoise/recording.h"

namespace mocapnoise {

// splitmix64 with Box-Muller normals; the same sequence everywhere.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next();
  double Uniform();  // [0, 1)
  double Normal();   // N(0, 1)

 private:
  uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// One noise realisation y_k (mm), k = 0..n-1, at interval tau0_s. Each term draws from its own
// stream derived from `seed`, so adding a term leaves the others' samples unchanged.
std::vector<double> SimulateSeries(const NoiseModel& model, int64_t n, double tau0_s,
                                   uint64_t seed);

struct SimulationOptions {
  double rate_hz = 120;
  double duration_s = 600;
  int markers = 2;
  uint64_t seed = 1;
  // Marker k rests at (166.5863 - 160.5775 k, 320, 14) mm, like the paper's T-frame pair.
  double spacing_mm = 160.5775;

  bool IsValid(std::string* error) const;
};

// markers x {x, y, z}, each axis an independent realisation of `model`, labelled M1, M2, ...
Recording SimulateRecording(const NoiseModel& model, const SimulationOptions& options);

}  // namespace mocapnoise
