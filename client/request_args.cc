#include "request_args.h"

#include "mocapnoise/error.h"
#include "recording_options.h"

namespace mocapnoise::cli {

namespace {

// --channels ... --totdev-bias-correction: the curves and how the data are cleaned.
void AddCurveOptions(CLI::App* cmd, report::SpecArgs& s) {
  cmd->add_option("--channels", s.channels,
                  "Comma list: LABEL.x|y|z, LABEL (its 3 axes), dist(A,B), or a column name.\n"
                  "Default: every axis of every marker, plus dist() for exactly two markers");
  cmd->add_option("--body", s.bodies,
                  "NAME=M1,M2,M3[,...]: a rigid body of >= 3 markers (repeatable). Adds the\n"
                  "channels NAME.rx|ry|rz (orientation noise about the body's principal axes,\n"
                  "mrad), NAME.tx|ty|tz (origin on those axes, mm) and NAME.fit_rms (markers'\n"
                  "residual to the rigid fit, mm); a frame with < 3 valid markers is a gap.\n"
                  "Without --channels only the bodies' channels are analysed; NAME in\n"
                  "--channels means its seven (docs/method.md §14)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd->add_option("--body-min-markers", s.body_min_markers,
                  "N | all: fewest valid markers a body's frame is fitted with; frames with\n"
                  "fewer are gaps. 3 keeps the most frames, but a thin subset of a body's\n"
                  "markers gives a noisier orientation (a warning says when that raises\n"
                  "NAME.rx|ry|rz by more than 5 %; bodies[].visible_sets in --json)")
      ->capture_default_str();
  cmd->add_option("--estimator", s.estimators,
                  "Comma list of adev, oadev, mdev, tdev, hdev, ohdev, totdev")
      ->capture_default_str();
  cmd->add_option("--taus", s.taus,
                  "octave | decade | all | per-decade:N | m:1,2,5,... | s:0.1,1,...")
      ->capture_default_str();
  cmd->add_option("--data-type", s.data_type,
                  "freq: values are the averaged quantity (positions, the paper's convention);\n"
                  "phase: values are integrated (time error)")
      ->capture_default_str();
  cmd->add_option("--hampel", s.hampel,
                  "off | WINDOW_S,NSIGMA. Default 1s,5 (unbiased white level);\n"
                  "the paper's 1s,3 biases white-noise AVAR by about -3.4 %")
      ->capture_default_str();
  cmd->add_option("--confidence", s.confidence,
                  "Two-sided confidence of lo/hi (chi-square, Greenhall EDF)")
      ->capture_default_str();
  cmd->add_option("--alpha", s.alpha,
                  "Noise type for the EDF and bounds, S_y ~ f^alpha: 2 white PM, 1 flicker PM,\n"
                  "0 white FM, -1 flicker FM, -2 random-walk FM (-3, -4 for hdev/ohdev).\n"
                  "Default: identified on octaves (lag-1 autocorrelation, B1) and held across tau\n"
                  "unless a change is significant (docs/method.md §3)");
  cmd->add_flag("--psd", s.psd, "Welch PSD with automatic line detection per channel");
  cmd->add_option(
      "--dynamic", s.dynamic,
      "WINDOW_S[,STEP_S]: dynamic Allan deviation. The estimators' curves in windows of\n"
      "WINDOW_S seconds every STEP_S (default WINDOW_S/4), each as analyze gives for that\n"
      "stretch cut out (gaps, noise identification, EDF bounds); change points where the\n"
      "noise at some tau changes significantly (first estimator, each window against the\n"
      "next one not overlapping it, 1 % family-wise false alarms per channel), located to\n"
      "one step; and the gross events the Hampel filter replaced, with their times.\n"
      "JSON: channels[].dynamic (docs/method.md §12)");
  cmd->add_flag("--totdev-bias-correction", s.totdev_bias_correction,
                "Apply Stable32's TOTDEV bias correction where alpha <= -1");
  cmd->add_option("--edf", s.edf,
                  "EDF of the bounds of adev/oadev/hdev/ohdev at m <= 33 (alpha <= 0):\n"
                  "sampled: the data are samples of the process, one per frame (exact for\n"
                  "white noise at m = 1, 2N/3); stable32: Greenhall & Riley's phase averaged\n"
                  "over each sample interval, as Stable32 computes it (17 % larger at m = 1,\n"
                  "14 % smaller at m = 4 for frame-by-frame white noise)")
      ->capture_default_str();
}

// --fit ... --seed: the noise-model fit.
void AddFitOptions(CLI::App* cmd, report::SpecArgs& s) {
  cmd->add_option("--fit", s.fit,
                  "Noise-model fit per channel: auto|varpro (variable projection, the default\n"
                  "method), sa-aco (the paper's annealing + ACO_R), lm (OLS baseline), none")
      ->capture_default_str();
  cmd->add_option("--gm", s.gm,
                  "Force K Gauss-Markov terms (0..4); default: choose (docs/method.md 4.5)");
  cmd->add_option("--sin", s.sin,
                  "Force J sinusoids (0..2), seeded from PSD lines; default: choose");
  cmd->add_option("--weights", s.weights,
                  "gls: Gamma deviance residuals weighted by the inverse correlation of the AVAR\n"
                  "estimates across tau (GMWM-style); edf: Gamma deviance with EDF weights\n"
                  "(octaves taken as independent); paper: Eq. 13 relative least squares; ols:\n"
                  "ordinary least squares")
      ->capture_default_str();
  cmd->add_option(
         "--bootstrap", s.bootstrap,
         "95 % intervals: with gls weights any value > 0 gives the asymptotic GLS\n"
         "intervals; with edf, paper or ols the parametric bootstrap replicates (0 = none)")
      ->capture_default_str();
  cmd->add_option("--seed", s.seed, "Seed of the bootstrap and of sa-aco")->capture_default_str();
}

}  // namespace

void AddSpecOptions(CLI::App* cmd, report::SpecArgs& s) {
  AddCurveOptions(cmd, s);
  AddFitOptions(cmd, s);
  AddRecordingOptions(cmd, s);
}

void AddAnalysisOptions(CLI::App* cmd, CommonInput& in, report::SpecArgs& s) {
  AddReadOptions(cmd, in);
  AddSpecOptions(cmd, s);
}

std::map<std::string, std::string> ParseLabels(const std::vector<std::string>& labels,
                                               const std::string& source) {
  std::map<std::string, std::string> out;
  for (const std::string& l : labels) {
    auto eq = l.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw SpecError(source + ": a label is KEY=VALUE (got '" + l + "')");
    }
    if (!out.emplace(l.substr(0, eq), l.substr(eq + 1)).second) {
      throw SpecError(source + ": the label '" + l.substr(0, eq) + "' is given twice");
    }
  }
  return out;
}

std::string FileName(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace mocapnoise::cli
