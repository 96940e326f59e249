#include "command_table.h"

#include <stdexcept>

namespace mocapnoise::cli {

int CommandTable::RunParsed() const {
  for (const auto& [cmd, run] : commands_) {
    if (cmd->parsed()) return run();
  }
  throw std::logic_error("no subcommand was parsed");
}

}  // namespace mocapnoise::cli
