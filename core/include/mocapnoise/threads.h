#pragma once
// The one CPU probe of the project: how many threads a budget means on this machine. The core
// sizes its thread pools with it, and mocapnoised its workers and their threads per job.

namespace mocapnoise {

// Threads for a budget of `requested` (0 or less: every hardware thread, at most 64; 1 when
// the hardware does not say).
int ResolveThreads(int requested);

}  // namespace mocapnoise
