#pragma once
// Words shared by the commands that send recordings (submit, stream, watch-dir).

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "mocapnoise/report/spec_args.h"

namespace mocapnoise::cli {

// The analysis options of `analyze` (--channels ... --seed), so a remote job computes what a
// local run would.
void AddSpecOptions(CLI::App* cmd, report::SpecArgs& s);

// KEY=VALUE words of --label; throws SpecError for any other shape.
std::map<std::string, std::string> ParseLabels(const std::vector<std::string>& labels);

// The last component of a path ("a/b.c3d" -> "b.c3d").
std::string FileName(const std::string& path);

}  // namespace mocapnoise::cli
