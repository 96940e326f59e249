#include "command_table.h"

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "exit_codes.h"

namespace mocapnoise::cli {

int CommandTable::RunParsed() const {
  for (const auto& [cmd, run] : commands_) {
    if (cmd->parsed()) return run();
  }
  throw std::logic_error("no subcommand was parsed");
}

namespace {

const char* ExitMeaning(int code) {
  switch (code) {
    case kExitOk:
      return "ok";
    case kExitFailure:
      return "other failure";
    case kExitUsage:
      return "invalid input or usage";
    case kExitJobFailed:
      return "the job failed or was cancelled";
    case kExitUnreachable:
      return "server unreachable, unauthenticated or not allowed";
    case kExitBusy:
      return "server busy (retry later)";
    case kExitNotStatic:
      return "the recording is not static";
    case kExitWarnings:
      return "--strict: a channel was not analysed in full";
    case kExitAnomaly:
      return "a step up the study's label made the noise larger";
    case kExitAlert:
      return "the job's check against its room's baseline is alert";
    default:
      return "?";
  }
}

std::string ExitStatusText(const std::vector<int>& codes) {
  std::string text = "Exit status:";
  for (size_t i = 0; i < codes.size(); ++i) {
    text += (i ? ", " : " ") + std::to_string(codes[i]) + " " + ExitMeaning(codes[i]);
  }
  return text + ".";
}

}  // namespace

void AddExitStatusHelp(CLI::App& app) {
  // 1 (other failure) last: it is what is not named.
  const std::vector<int> local = {kExitOk, kExitUsage, kExitFailure};
  const std::vector<int> remote = {kExitOk, kExitUsage, kExitUnreachable, kExitBusy, kExitFailure};
  const std::vector<int> strict = {kExitOk, kExitUsage, kExitNotStatic, kExitWarnings,
                                   kExitFailure};
  const std::vector<int> job = {kExitOk,          kExitUsage, kExitJobFailed,
                                kExitUnreachable, kExitBusy,  kExitNotStatic,
                                kExitWarnings,    kExitAlert, kExitFailure};
  const std::map<std::string, std::vector<int>> by_command = {
      {"analyze", strict},
      {"noisemap", strict},
      {"inspect", local},
      {"simulate", local},
      {"compare", {kExitOk, kExitUsage, kExitUnreachable, kExitBusy, kExitAnomaly, kExitFailure}},
      {"submit", job},
      {"stream", job},
      // A server that is down or busy is tried again at the next scan; --once exits 4 or 5.
      {"watch-dir",
       {kExitOk, kExitUsage, kExitJobFailed, kExitUnreachable, kExitBusy, kExitAlert,
        kExitFailure}},
      {"status", remote},
      {"watch", {kExitOk, kExitUsage, kExitJobFailed, kExitUnreachable, kExitBusy, kExitFailure}},
      {"result",
       {kExitOk, kExitUsage, kExitJobFailed, kExitUnreachable, kExitBusy, kExitNotStatic,
        kExitWarnings, kExitFailure}},
      {"cancel", remote},
      {"list", remote},
      {"server-status", remote},
      {"health", remote},
      {"baseline", remote},
  };
  std::vector<int> all;
  for (int code = kExitOk; code <= kExitAlert; ++code) all.push_back(code);
  app.footer(ExitStatusText(all) + " Each command's --help lists the ones it returns.");
  for (CLI::App* cmd : app.get_subcommands({})) {
    const auto it = by_command.find(cmd->get_name());
    const std::string text = ExitStatusText(it == by_command.end() ? local : it->second);
    cmd->footer(text);
    for (CLI::App* sub : cmd->get_subcommands({})) sub->footer(text);
  }
}

}  // namespace mocapnoise::cli
