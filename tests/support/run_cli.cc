#include "support/run_cli.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "support/refdata.h"

namespace mocapnoise::testing {

std::string CliPath() {
  const char* env = std::getenv("MOCAPNOISE_CLI");
  return env ? env : "build/client/mocapnoise";
}

CliRun RunCli(const std::string& args) {
  namespace fs = std::filesystem;
  // Per process: ctest runs each test case as a process of its own, several at once.
  const fs::path dir = fs::temp_directory_path() / ("mocapnoise_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string out = (dir / "out").string(), err = (dir / "err").string();
  const int status = std::system((CliPath() + " " + args + " >" + out + " 2>" + err).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadText(out), ReadText(err)};
}

}  // namespace mocapnoise::testing
