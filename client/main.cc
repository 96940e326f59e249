// mocapnoise: the command-line client. Local: analyze, inspect, simulate, compare. Remote (a
// mocapnoised): submit, stream, watch-dir, status, watch, result, cancel, list, server-status,
// health. Exit status: exit_codes.h.

#include <CLI/CLI.hpp>
#include <iostream>

#include "command_table.h"
#include "exit_codes.h"
#include "local_commands.h"
#include "mocapnoise/version.h"
#ifdef MOCAPNOISE_WITH_REMOTE
#include "mocapnoise/api/heap_tuning.h"
#include "remote_commands.h"
#endif

namespace mocapnoise::cli {
namespace {

void AddCommands(CLI::App& app, CommandTable& commands) {
  AddAnalyzeCommand(app, commands);
  AddInspectCommand(app, commands);
  AddSimulateCommand(app, commands);
  AddCompareCommand(app, commands);
  AddNoiseMapCommand(app, commands);
#ifdef MOCAPNOISE_WITH_REMOTE
  // The analysis options of submit, stream and watch-dir take the words of `analyze`, so a
  // remote job computes what a local run would.
  AddSubmitCommand(app, commands);
  AddStreamCommand(app, commands);
  AddWatchDirCommand(app, commands);
  AddQueryCommands(app, commands);
  AddBaselineCommand(app, commands);
#endif
}

// An error that escapes a command is printed and becomes the exit status (ExitCodeFor).
int RunReportingErrors(const CommandTable& commands) {
  try {
    return commands.RunParsed();
  } catch (const std::exception& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return ExitCodeFor(e);
  }
}

}  // namespace
}  // namespace mocapnoise::cli

int main(int argc, char** argv) {
#ifdef MOCAPNOISE_WITH_REMOTE
  mocapnoise::api::TuneHeapForLargeMessages();
#endif
  CLI::App app{
      "mocapnoise: noise of optical motion-capture systems from static-marker recordings.\n"
      "Allan-family deviations (Stable32-exact) with confidence bounds, Hampel cleaning, PSD\n"
      "lines, noise-model fits and the paper's marker-pair statistics."};
  app.set_version_flag("--version", std::string("mocapnoise ") + mocapnoise::kVersion);
  app.require_subcommand(1);
  mocapnoise::cli::CommandTable commands;
  mocapnoise::cli::AddCommands(app, commands);
  mocapnoise::cli::AddExitStatusHelp(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? mocapnoise::cli::kExitOk : mocapnoise::cli::kExitUsage;
  }
  return mocapnoise::cli::RunReportingErrors(commands);
}
