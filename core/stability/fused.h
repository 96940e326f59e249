#pragma once
// Internal: many averaging factors in one cache-blocked pass over the phase array.
//
// Why: one tau of OADEV on 3.9 M points streams three 31 MB regions from memory, so a
// per-tau loop is memory-bound (about 2.5 ms a tau here). For octave factors the offsets
// {0, m, 2m, 3m} of all taus coincide (2m of one tau is m of the next), so walking the array
// in blocks and evaluating every tau on each block loads each region once for several taus.
// Within a block, runs of octave taus share their loads in registers too (fused.cc).

#include <cstdint>
#include <span>
#include <vector>

namespace mocapnoise::stability_internal {

// One tau's share of a fused pass: terms start at indices [lo, hi) of the array.
struct FusedTau {
  int64_t m = 0;
  int64_t lo = 0, hi = 0;
};

// Sum over i in [lo, hi) of (a[i+2m] - 2a[i+m] + a[i])^2 (order 2) or
// (a[i+3m] - 3a[i+2m] + 3a[i+m] - a[i])^2 (order 3), for every tau, on `threads` threads.
// If `gap_prefix` is non-null, a term counts only when gap_prefix[i + order*m] ==
// gap_prefix[i] (no gap interval inside it) and terms[k] receives the count.
void FusedDifferenceSums(const double* a, int order, std::span<const FusedTau> taus,
                         const uint32_t* gap_prefix, std::span<double> sums,
                         std::span<int64_t> terms, int threads);

// Modified Allan sums: sum over j in [0, n-3m] of v_j^2 with
// v_j = sum_{i=j}^{j+m-1} (x_{i+2m} - 2x_{i+m} + x_i), for every m; gap-free data only.
void FusedModifiedSums(const double* x, int64_t n, std::span<const int64_t> ms,
                       std::span<double> sums, int threads);

}  // namespace mocapnoise::stability_internal
