// `mocapnoise analyze`: Allan-deviation curves (and fits) of a recording, computed here.

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "exit_codes.h"
#include "local_commands.h"
#include "local_input.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/report/result_json.h"
#include "mocapnoise/report/spec_args.h"
#include "plot.h"
#include "table.h"

namespace mocapnoise::cli {

namespace {

struct AnalyzeArgs {
  CommonInput in;
  report::SpecArgs spec;
  bool json_out = false, csv_out = false;
  std::string output, plot;
};

std::ostream* OpenOutput(const std::string& path, std::ofstream& file) {
  if (path.empty() || path == "-") return &std::cout;
  file.open(path, std::ios::trunc);
  if (!file) throw std::runtime_error("cannot write " + path);
  return &file;
}

int RunAnalyze(const AnalyzeArgs& a) {
  AnalysisSpec spec = report::BuildSpec(a.spec);
  if (a.json_out && a.csv_out) throw UsageError("give --json or --csv, not both");
  Recording rec = ReadRecording(a.in.path, a.in.Options());
  ProgressSink sink;
  AnalysisResult result = Analyze(rec, spec, sink);
  std::ofstream file;
  std::ostream* out = OpenOutput(a.output, file);
  nlohmann::json j = report::AnalysisToJson(result);
  if (!a.plot.empty()) {
    std::ofstream svg(a.plot, std::ios::trunc);
    if (!svg) throw std::runtime_error("cannot write " + a.plot);
    svg << PlotSvg(j);
  }
  if (a.json_out) {
    *out << j.dump(1) << "\n";
  } else if (a.csv_out) {
    WriteAnalysisCsv(j, *out);
  } else {
    WriteAnalysisTable(j, *out);
  }
  return kExitOk;
}

// --channels ... --totdev-bias-correction: the curves and how the data are cleaned.
void AddCurveOptions(CLI::App* analyze, report::SpecArgs& s) {
  analyze->add_option("--channels", s.channels,
                      "Comma list: LABEL.x|y|z, LABEL (its 3 axes), dist(A,B), or a column name.\n"
                      "Default: every axis of every marker, plus dist() for exactly two markers");
  analyze
      ->add_option("--estimator", s.estimators,
                   "Comma list of adev, oadev, mdev, tdev, hdev, ohdev, totdev")
      ->capture_default_str();
  analyze
      ->add_option("--taus", s.taus,
                   "octave | decade | all | per-decade:N | m:1,2,5,... | s:0.1,1,...")
      ->capture_default_str();
  analyze
      ->add_option("--data-type", s.data_type,
                   "freq: values are the averaged quantity (positions, the paper's convention);\n"
                   "phase: values are integrated (time error)")
      ->capture_default_str();
  analyze
      ->add_option("--hampel", s.hampel,
                   "off | WINDOW_S,NSIGMA. Default 1s,5 (unbiased white level);\n"
                   "the paper's 1s,3 biases white-noise AVAR by about -3.4 %")
      ->capture_default_str();
  analyze
      ->add_option("--confidence", s.confidence,
                   "Two-sided confidence of lo/hi (chi-square, Greenhall EDF)")
      ->capture_default_str();
  analyze->add_flag("--psd", s.psd, "Welch PSD with automatic line detection per channel");
  analyze->add_flag("--totdev-bias-correction", s.totdev_bias_correction,
                    "Apply Stable32's TOTDEV bias correction where alpha <= -1");
}

// --fit ... --seed: the noise-model fit.
void AddFitOptions(CLI::App* analyze, report::SpecArgs& s) {
  analyze
      ->add_option("--fit", s.fit,
                   "Noise-model fit per channel: auto|varpro (variable projection, the default\n"
                   "method), sa-aco (the paper's annealing + ACO_R), lm (OLS baseline), none")
      ->capture_default_str();
  analyze->add_option("--gm", s.gm,
                      "Force K Gauss-Markov terms (0..4); default: choose (docs/method.md 4.5)");
  analyze->add_option("--sin", s.sin,
                      "Force J sinusoids (0..2), seeded from PSD lines; default: choose");
  analyze
      ->add_option("--weights", s.weights,
                   "gls: Gamma deviance residuals weighted by the inverse correlation of the AVAR\n"
                   "estimates across tau (GMWM-style); edf: Gamma deviance with EDF weights\n"
                   "(octaves taken as independent); paper: Eq. 13 relative least squares; ols:\n"
                   "ordinary least squares")
      ->capture_default_str();
  analyze
      ->add_option("--bootstrap", s.bootstrap,
                   "Parametric bootstrap replicates for 95 % intervals (0 = none)")
      ->capture_default_str();
  analyze->add_option("--seed", s.seed, "Seed of the bootstrap and of sa-aco")
      ->capture_default_str();
}

}  // namespace

void AddAnalyzeCommand(CLI::App& app, CommandTable& commands) {
  auto a = std::make_shared<AnalyzeArgs>();
  CLI::App* analyze = app.add_subcommand("analyze", "Allan-deviation curves of a recording");
  AddInputOptions(analyze, a->in);
  AddCurveOptions(analyze, a->spec);
  analyze->add_flag("--json", a->json_out, "JSON (schema mocapnoise.analysis/1)");
  analyze->add_flag("--csv", a->csv_out, "CSV, one row per channel, estimator and tau");
  analyze->add_option("-o,--output", a->output, "Write to FILE instead of standard output");
  AddFitOptions(analyze, a->spec);
  analyze->add_option("--plot", a->plot, "Write an SVG plot (one panel per channel) to FILE.svg");
  commands.Add(analyze, [a] { return RunAnalyze(*a); });
}

}  // namespace mocapnoise::cli
