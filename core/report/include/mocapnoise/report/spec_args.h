#pragma once
// AnalysisSpec from the text options of `mocapnoise analyze` (and the identical fields of the
// v1 API's AnalysisSpec message), so the CLI and the server build the same spec from the
// same words and a remote job returns the numbers of a local run.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/io.h"

namespace mocapnoise::report {

struct SpecArgs {
  std::string channels;                // comma list; empty = default channels
  std::vector<std::string> bodies;     // --body NAME=M1,M2,M3[,...], one per body
  std::string body_min_markers = "3";  // --body-min-markers N | all
  std::string estimators = "oadev";    // comma list
  std::string taus = "octave";
  std::string data_type = "freq";  // freq | phase
  std::string hampel = "1s,5";     // off | WINDOW_S,NSIGMA
  double confidence = 0.683;
  bool psd = false;
  bool totdev_bias_correction = false;
  std::string edf = "sampled";  // sampled | stable32 (EdfModel)
  std::string dynamic;          // --dynamic WINDOW_S[,STEP_S]; empty = none
  std::optional<int> alpha;     // fixed power-law alpha for the EDF; empty = identified (held)
  std::string fit = "none";     // none | auto | varpro | sa-aco | lm
  std::string weights = "gls";
  std::optional<int> gm, sin;
  int bootstrap = 200;
  uint64_t seed = 1;
  // The static check (static_check.h).
  bool allow_motion = false;
  double static_limit_mm = 5.0;
  double static_limit_mrad = 20.0;  // a rigid body's orientation
  // How the file is read (ReadOptions): --unit, --model-outputs, --resample, --max-gap.
  std::string unit;
  bool model_outputs = false;
  std::optional<double> resample_hz;
  double max_gap_s = 0.05;
};

// Throws SpecError naming the option (as its CLI flag) and the accepted values.
AnalysisSpec BuildSpec(const SpecArgs& args);

// Copies the reading words (--unit, --model-outputs, --resample, --max-gap, and --channels and
// the --body markers as the markers to decode) into `options`; throws SpecError for a bad rate
// or gap.
void ApplyReadArgs(const SpecArgs& args, ReadOptions& options);

// Splits on commas that are not inside parentheses, so dist(A,B) stays whole.
std::vector<std::string> SplitList(const std::string& s);

}  // namespace mocapnoise::report
