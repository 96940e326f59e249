#pragma once
// What the CPU this process runs on can do, probed once. Kernels with a vector path check
// here before they take it, so one binary runs on any x86-64 (and elsewhere, without them).

namespace mocapnoise::util {

struct CpuFeatures {
  bool avx2 = false;
  bool fma = false;
};

const CpuFeatures& Cpu();

}  // namespace mocapnoise::util
