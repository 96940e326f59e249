#pragma once
// Exit status of the CLI (README "Exit status", for hooks), and the one mapping of an error
// that escapes a command to it.

#include <exception>
#include <string>

#include "mocapnoise/error.h"

namespace mocapnoise::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;  // anything else
constexpr int kExitUsage = 2;    // invalid input or usage
// Remote commands only.
constexpr int kExitJobFailed = 3;    // the job failed or was cancelled
constexpr int kExitUnreachable = 4;  // server unreachable, unauthenticated or not allowed
constexpr int kExitBusy = 5;         // RESOURCE_EXHAUSTED: retry later
// Analysed, but the result needs a person (recording_options.h).
constexpr int kExitNotStatic = 6;  // static_check not_static: motion, not noise
constexpr int kExitWarnings = 7;   // --strict: a channel was not analysed in full

// A failed RPC or job, carrying the exit status its gRPC code maps to (client.cc).
class RemoteError : public Error {
 public:
  RemoteError(int exit_code, const std::string& what) : Error(what), exit_code_(exit_code) {}
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_;
};

// Bad input or a bad option value is the user's to fix (2); a remote failure keeps the status
// its code maps to; anything else, a cancelled analysis included, is 1.
inline int ExitCodeFor(const std::exception& e) {
  if (const auto* remote = dynamic_cast<const RemoteError*>(&e)) return remote->exit_code();
  switch (KindOf(e)) {
    case ErrorKind::kInput:
    case ErrorKind::kSpec:
    case ErrorKind::kConfig:
      return kExitUsage;
    default:
      return kExitFailure;
  }
}

}  // namespace mocapnoise::cli
