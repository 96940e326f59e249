#pragma once
// The analysis options: one definition of the words (and help texts) that choose what is
// computed, registered by every command that analyses a recording (analyze, submit, stream,
// watch-dir), so a remote job computes what a local run would and a word added here is taken
// by all of them. Plus the label and file-name helpers of the commands that send recordings.

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "local_input.h"
#include "mocapnoise/report/spec_args.h"

namespace mocapnoise::cli {

// --channels ... --seed: the curves, the cleaning and the noise-model fit.
void AddSpecOptions(CLI::App* cmd, report::SpecArgs& s);

// Every analysis option: how the file is read (--format, --rate, --tau0, local_input.h) and
// AddSpecOptions. FILE is added by each command (its meaning differs: stream takes "-").
void AddAnalysisOptions(CLI::App* cmd, CommonInput& in, report::SpecArgs& s);

// KEY=VALUE words of --label; throws SpecError for any other shape.
// KEY=VALUE items; a malformed item or a key given twice is a SpecError naming `source`.
std::map<std::string, std::string> ParseLabels(const std::vector<std::string>& labels,
                                               const std::string& source = "--label");

// The last component of a path ("a/b.c3d" -> "b.c3d").
std::string FileName(const std::string& path);

}  // namespace mocapnoise::cli
