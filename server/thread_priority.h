#pragma once
// Background threads yield the CPU to gRPC's: on a loaded node a status query must not wait
// behind an analysis or an upload's hashing. Linux keeps a nice value per thread, and threads
// a thread starts (an analysis's channel threads) inherit it.

namespace mocapnoise::server {

// Nice values for this thread's kind of work (0 is gRPC's and the default). Analysis threads
// also run under SCHED_BATCH: they never preempt a thread that wakes up, so an RPC that
// arrives while both cores fit gets a core at once; they still get every idle cycle.
enum class ThreadRole { kDisk = 5, kAnalysis = 19 };

// Lowers the calling thread's priority; failures are ignored (the work still runs).
void SetThisThreadRole(ThreadRole role);

}  // namespace mocapnoise::server
