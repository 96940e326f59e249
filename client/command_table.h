#pragma once
// The subcommands main() can run. Each registration function adds its subcommand with the
// action to run when the command line chose it; the action owns the option storage, so main()
// keeps no per-command variables.

#include <CLI/CLI.hpp>
#include <functional>
#include <utility>
#include <vector>

namespace mocapnoise::cli {

class CommandTable {
 public:
  using Action = std::function<int()>;

  void Add(CLI::App* cmd, Action run) { commands_.emplace_back(cmd, std::move(run)); }

  // Runs the parsed subcommand's action and returns its exit status. The app requires one
  // subcommand, so after a successful parse there always is one.
  int RunParsed() const;

 private:
  std::vector<std::pair<CLI::App*, Action>> commands_;
};

// Sets each subcommand's help footer to the exit statuses it can return (exit_codes.h, README
// "Exit status for hooks"), and the app's to all of them.
void AddExitStatusHelp(CLI::App& app);

}  // namespace mocapnoise::cli
