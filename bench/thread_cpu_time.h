#pragma once
// The calling thread's CPU time in s: the benchmarks' clock. The machine is shared, and wall
// time counts other processes' turns.

#include <time.h>  // NOLINT(modernize-deprecated-headers): clock_gettime is POSIX

inline double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}
