#pragma once
// The mocapnoise command line run as a user runs it, for the CLI tests (run from the
// repository root, as ctest does).

#include <string>

namespace mocapnoise::testing {

struct CliRun {
  int exit_code;  // -1 when the process did not exit normally
  std::string out, err;
};

// $MOCAPNOISE_CLI, else build/client/mocapnoise.
std::string CliPath();

// CliPath() + " " + args through the shell (args are shell words: quote paths with spaces),
// stdout and stderr captured through files in a folder of this process under the temp dir.
CliRun RunCli(const std::string& args);

}  // namespace mocapnoise::testing
