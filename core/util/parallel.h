#pragma once
// The one way core runs work on several threads. How work is split never depends on the
// number of threads, so results are the same bits whatever thread budget a caller gives.

#include <cstddef>
#include <functional>

#include "mocapnoise/threads.h"

namespace mocapnoise::util {

using mocapnoise::ResolveThreads;  // the public CPU probe (mocapnoise/threads.h)

// Runs task(i) for every i in [0, tasks) on up to `threads` threads, the calling one among
// them (threads <= 1: in index order on the caller). When a task throws, tasks not yet begun
// are skipped and, after all threads joined, the exception of the lowest failing index is
// rethrown.
void ParallelFor(size_t tasks, int threads, const std::function<void(size_t)>& task);

}  // namespace mocapnoise::util
