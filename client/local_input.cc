#include "local_input.h"

#include <cmath>

namespace mocapnoise::cli {

ReadOptions CommonInput::Options() const {
  ReadOptions o;
  auto f = ParseFormat(format);
  if (!f) throw UsageError("--format must be auto, c3d, csv, trc or series (got '" + format + "')");
  o.format = *f;
  if (rate_hz && tau0_s) throw UsageError("give --rate or --tau0, not both");
  if (rate_hz) {
    if (!(*rate_hz > 0) || !std::isfinite(*rate_hz))
      throw UsageError("--rate must be a positive number of Hz");
    o.rate_hz = *rate_hz;
  }
  if (tau0_s) {
    if (!(*tau0_s > 0) || !std::isfinite(*tau0_s))
      throw UsageError("--tau0 must be a positive number of seconds");
    o.rate_hz = 1.0 / *tau0_s;
  }
  return o;
}

void AddReadOptions(CLI::App* cmd, CommonInput& in) {
  cmd->add_option("--format", in.format, "auto|c3d|csv|trc|series (auto: by content and extension)")
      ->capture_default_str();
  cmd->add_option("--rate", in.rate_hz,
                  "Sample rate in Hz (plain CSV and series; overrides the file's rate)");
  cmd->add_option("--tau0", in.tau0_s, "Sample interval in s (alternative to --rate)");
}

void AddInputOptions(CLI::App* cmd, CommonInput& in) {
  cmd->add_option("FILE", in.path,
                  "Recording: C3D, Vicon CSV or plain CSV, TRC, or a series (one value per line)")
      ->required();
  AddReadOptions(cmd, in);
}

}  // namespace mocapnoise::cli
