#include "request_args.h"

#include "mocapnoise/error.h"
#include "recording_options.h"

namespace mocapnoise::cli {

void AddSpecOptions(CLI::App* cmd, report::SpecArgs& s) {
  cmd->add_option("--channels", s.channels, "As analyze --channels");
  cmd->add_option("--estimator", s.estimators, "As analyze --estimator")->capture_default_str();
  cmd->add_option("--taus", s.taus, "As analyze --taus")->capture_default_str();
  cmd->add_option("--data-type", s.data_type, "As analyze --data-type")->capture_default_str();
  cmd->add_option("--hampel", s.hampel, "As analyze --hampel")->capture_default_str();
  cmd->add_option("--confidence", s.confidence, "As analyze --confidence")->capture_default_str();
  cmd->add_flag("--psd", s.psd, "As analyze --psd");
  cmd->add_flag("--totdev-bias-correction", s.totdev_bias_correction, "As analyze");
  cmd->add_option("--fit", s.fit, "As analyze --fit")->capture_default_str();
  cmd->add_option("--gm", s.gm, "As analyze --gm");
  cmd->add_option("--sin", s.sin, "As analyze --sin");
  cmd->add_option("--weights", s.weights, "As analyze --weights")->capture_default_str();
  cmd->add_option("--bootstrap", s.bootstrap, "As analyze --bootstrap")->capture_default_str();
  cmd->add_option("--seed", s.seed, "As analyze --seed")->capture_default_str();
  AddRecordingOptions(cmd, s);
}

std::map<std::string, std::string> ParseLabels(const std::vector<std::string>& labels) {
  std::map<std::string, std::string> out;
  for (const std::string& l : labels) {
    auto eq = l.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw SpecError("--label must be KEY=VALUE (got '" + l + "')");
    }
    out[l.substr(0, eq)] = l.substr(eq + 1);
  }
  return out;
}

std::string FileName(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace mocapnoise::cli
