#pragma once
// Options for real recordings, the same words on analyze, submit, stream and watch-dir: units,
// C3D model outputs, irregular time columns and the static check; and the exit status a
// result gives (README "Real recordings").

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "mocapnoise/report/spec_args.h"

namespace mocapnoise::cli {

// --unit, --model-outputs, --resample, --max-gap, --allow-motion, --static-limit.
void AddRecordingOptions(CLI::App* cmd, report::SpecArgs& s);

// The exit status of an analysis document: kExitNotStatic when its static check says
// not_static (and motion was not allowed) and `motion_fails`; kExitWarnings when `strict` and
// a channel was not analysed in full; else kExitOk.
int ResultExitCode(const nlohmann::json& analysis, bool motion_fails, bool strict);

}  // namespace mocapnoise::cli
