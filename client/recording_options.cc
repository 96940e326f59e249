#include "recording_options.h"

#include <iostream>
#include <string>
#include <vector>

#include "exit_codes.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

void AddRecordingOptions(CLI::App* cmd, report::SpecArgs& s) {
  cmd->add_option("--unit", s.unit,
                  "Unit of the values where the file names none (plain CSV columns without a "
                  "unit suffix, series, a C3D without POINT:UNITS)");
  cmd->add_flag("--model-outputs", s.model_outputs,
                "C3D: analyse the model outputs (POINT:ANGLES, FORCES, MOMENTS, POWERS, "
                "SCALARS) in their own units; by default they are listed as skipped");
  cmd->add_option("--resample", s.resample_hz,
                  "Put irregular sample times (a time column) on a grid of HZ: cell means, "
                  "runs of empty cells up to --max-gap bridged linearly, longer ones gaps");
  cmd->add_option("--max-gap", s.max_gap_s, "Longest run of empty cells --resample bridges (s)")
      ->capture_default_str();
  cmd->add_flag(
      "--allow-motion", s.allow_motion,
      "The markers and bodies may move: a not_static verdict is no warning and no exit status 6");
  cmd->add_option("--static-limit", s.static_limit_mm,
                  "Movement (mm, 0.1 s block medians) above which a recording is not_static")
      ->capture_default_str();
  cmd->add_option("--static-limit-mrad", s.static_limit_mrad,
                  "Turn of a rigid body (mrad, 0.1 s block medians of NAME.rx|ry|rz) above which "
                  "a recording is not_static")
      ->capture_default_str();
}

namespace {

// Stderr says why the status is not 0, also under --json, where stdout holds only the JSON.
void SayWhy(const nlohmann::json& a, int status, const std::string& why) {
  const nlohmann::json& in = a.contains("input") ? a["input"] : nlohmann::json::object();
  std::cerr << "mocapnoise: " << report::Escaped(in.value("path", std::string("input")))
            << ": exit " << status << ": " << report::Escaped(why) << "\n";
}

}  // namespace

int ResultExitCode(const nlohmann::json& a, bool motion_fails, bool strict) {
  const nlohmann::json& s = a.contains("static_check") ? a["static_check"] : nlohmann::json();
  if (motion_fails && s.is_object() && s.value("verdict", "") == "not_static" &&
      !s.value("allow_motion", false)) {
    SayWhy(a, kExitNotStatic,
           "not static: " + s.value("reason", std::string("the markers moved")) +
               " (--allow-motion if the motion is expected)");
    return kExitNotStatic;
  }
  if (strict) {
    std::vector<std::string> partial;
    for (const nlohmann::json& c : a.value("channels", nlohmann::json::array())) {
      if (c.value("status", "ok") != "ok") {
        partial.push_back(c.value("name", std::string("?")) + " (" + c.value("status", "") + ")");
      }
    }
    const nlohmann::json skipped = a.value("skipped_channels", nlohmann::json::array());
    if (!partial.empty() || !skipped.empty()) {
      std::string why = "--strict: ";
      if (!partial.empty()) {
        why += std::to_string(partial.size()) + " channel(s) not analysed in full, first " +
               partial.front();
      }
      if (!skipped.empty()) {
        if (!partial.empty()) why += "; ";
        why += std::to_string(skipped.size()) + " channel(s) skipped";
      }
      SayWhy(a, kExitWarnings, why + " (the warnings in the output say why)");
      return kExitWarnings;
    }
  }
  return kExitOk;
}

}  // namespace mocapnoise::cli
