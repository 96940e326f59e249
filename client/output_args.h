#pragma once
// The output options: one definition of --json, --csv, -o and --plot for every command that
// prints an analysis (analyze, submit, stream, result), and the one writer of an analysis in
// the form they ask for.

#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

namespace mocapnoise::cli {

struct OutputArgs {
  bool json = false, csv = false;
  std::string output;  // -o FILE; empty or "-": standard output
  std::string plot;    // --plot FILE.svg
  // --strict: the exit status says when a channel was not analysed in full (7) or the
  // recording is not static (6); see ResultExitCode.
  bool strict = false;

  // Throws UsageError for --json with --csv.
  void Check() const;
  // --csv and --plot describe a result: a remote command given them waits for it.
  bool NeedsResult() const { return csv || !plot.empty() || strict; }
};

// --json, --csv, -o/--output, --plot, --strict. json_help says what --json prints for this command.
void AddOutputOptions(CLI::App* cmd, OutputArgs& o, const std::string& json_help);

// Calls write with standard output, or with a temporary file beside -o FILE that replaces FILE
// only once write has returned: FILE holds a whole output or its previous content, never half
// of one (a hook's result survives a failed run).
void WriteOutput(const OutputArgs& o, const std::function<void(std::ostream&)>& write);

// The analysis as asked: the SVG plot when --plot, then JSON, CSV or the table (WriteOutput).
void WriteAnalysis(const nlohmann::json& analysis, const OutputArgs& o);

}  // namespace mocapnoise::cli
