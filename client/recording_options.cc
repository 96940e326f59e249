#include "recording_options.h"

#include "exit_codes.h"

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
  cmd->add_flag("--allow-motion", s.allow_motion,
                "The markers may move: a not_static verdict is no warning and no exit status 6");
  cmd->add_option("--static-limit", s.static_limit_mm,
                  "Movement (mm, 0.1 s block medians) above which a recording is not_static")
      ->capture_default_str();
}

int ResultExitCode(const nlohmann::json& a, bool motion_fails, bool strict) {
  const nlohmann::json& s = a.contains("static_check") ? a["static_check"] : nlohmann::json();
  if (motion_fails && s.is_object() && s.value("verdict", "") == "not_static" &&
      !s.value("allow_motion", false)) {
    return kExitNotStatic;
  }
  if (strict) {
    for (const nlohmann::json& c : a.value("channels", nlohmann::json::array())) {
      if (c.value("status", "ok") != "ok") return kExitWarnings;
    }
    if (!a.value("skipped_channels", nlohmann::json::array()).empty()) return kExitWarnings;
  }
  return kExitOk;
}

}  // namespace mocapnoise::cli
