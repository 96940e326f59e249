#pragma once
// Exit status of the CLI (README "Exit status", for hooks).

namespace mocapnoise::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // anything else
constexpr int kExitUsage = 2;    // invalid input or usage
// Remote commands only.
constexpr int kExitJobFailed = 3;    // the job failed or was cancelled
constexpr int kExitUnreachable = 4;  // server unreachable, unauthenticated or not allowed
constexpr int kExitBusy = 5;         // RESOURCE_EXHAUSTED: retry later

}  // namespace mocapnoise::cli
