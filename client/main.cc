// mocapnoise: the command-line client. Local: analyze, inspect, simulate. Remote (a mocapnoised):
// submit, stream, status, watch, result, list, cancel, server-status, health.
// Exit status: 0 success, 2 invalid input or usage, 1 other failure; remote commands add 3 (job
// failed), 4 (unreachable or unauthenticated) and 5 (server busy).

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/report/model_json.h"
#include "mocapnoise/report/result_json.h"
#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/version.h"
#include "plot.h"
#include "table.h"
#ifdef MOCAPNOISE_WITH_REMOTE
#include "mocapnoise/api/heap_tuning.h"
#include "remote.h"
#endif

namespace mocapnoise {
namespace {

using nlohmann::json;

constexpr int kExitOk = 0, kExitFailure = 1, kExitUsage = 2;

// Usage mistakes; like std::invalid_argument from the core (a request it cannot take), they
// exit with status 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

struct CommonInput {
  std::string path;
  std::string format = "auto";
  std::optional<double> rate_hz, tau0_s;

  ReadOptions Options() const {
    ReadOptions o;
    auto f = ParseFormat(format);
    if (!f)
      throw UsageError("--format must be auto, c3d, csv, trc or series (got '" + format + "')");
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
};

void AddInputOptions(CLI::App* cmd, CommonInput& in) {
  cmd->add_option("FILE", in.path,
                  "Recording: C3D, Vicon CSV or plain CSV, TRC, or a series (one value per line)")
      ->required();
  cmd->add_option("--format", in.format, "auto|c3d|csv|trc|series (auto: by content and extension)")
      ->capture_default_str();
  cmd->add_option("--rate", in.rate_hz,
                  "Sample rate in Hz (plain CSV and series; overrides the file's rate)");
  cmd->add_option("--tau0", in.tau0_s, "Sample interval in s (alternative to --rate)");
}

std::ostream* OpenOutput(const std::string& path, std::ofstream& file) {
  if (path.empty() || path == "-") return &std::cout;
  file.open(path, std::ios::trunc);
  if (!file) throw std::runtime_error("cannot write " + path);
  return &file;
}

struct FitArgs {
  std::string fit = "none", weights = "edf";
  std::optional<int> gm, sin;
  int bootstrap = 200;
  uint64_t seed = 1;
  std::string plot;
};

int RunAnalyze(const CommonInput& in, const std::string& channels, const std::string& estimators,
               const std::string& taus, const std::string& data_type, const std::string& hampel,
               double confidence, bool psd, bool json_out, bool csv_out, bool totdev_bias,
               const std::string& output, const FitArgs& fa) {
  report::SpecArgs args;
  args.channels = channels;
  args.estimators = estimators;
  args.taus = taus;
  args.data_type = data_type;
  args.hampel = hampel;
  args.confidence = confidence;
  args.psd = psd;
  args.totdev_bias_correction = totdev_bias;
  args.fit = fa.fit;
  args.weights = fa.weights;
  args.gm = fa.gm;
  args.sin = fa.sin;
  args.bootstrap = fa.bootstrap;
  args.seed = fa.seed;
  AnalysisSpec spec = report::BuildSpec(args);
  if (json_out && csv_out) throw UsageError("give --json or --csv, not both");
  Recording rec = ReadRecording(in.path, in.Options());
  ProgressSink sink;
  AnalysisResult result = Analyze(rec, spec, sink);
  std::ofstream file;
  std::ostream* out = OpenOutput(output, file);
  json j = report::AnalysisToJson(result);
  if (!fa.plot.empty()) {
    std::ofstream svg(fa.plot, std::ios::trunc);
    if (!svg) throw std::runtime_error("cannot write " + fa.plot);
    svg << cli::PlotSvg(j);
  }
  if (json_out) {
    *out << j.dump(1) << "\n";
  } else if (csv_out) {
    cli::WriteAnalysisCsv(j, *out);
  } else {
    cli::WriteAnalysisTable(j, *out);
  }
  return kExitOk;
}

int RunInspect(const CommonInput& in, bool json_out, const std::vector<std::string>& point_at) {
  Recording rec = ReadRecording(in.path, in.Options());
  json j;
  j["path"] = rec.path;
  j["format"] = rec.format;
  j["rate_hz"] = rec.rate_hz;
  j["frames"] = rec.frames;
  j["points"] = rec.markers.size();
  j["units"] = rec.unit;
  j["first_frame"] = rec.first_frame_number;
  j["last_frame"] = rec.frames ? rec.first_frame_number + rec.frames - 1 : 0;
  std::vector<std::string> labels;
  for (const MarkerTrack& m : rec.markers) labels.push_back(m.label);
  j["labels"] = labels;
  std::vector<std::string> columns;
  for (const SignalColumn& c : rec.columns) columns.push_back(c.name);
  j["columns"] = columns;
  j["processor"] = nullptr;
  j["storage"] = nullptr;
  j["analog_channels"] = 0;
  j["analog_rate_hz"] = 0;
  std::vector<std::string> scale_warnings;
  for (const std::string& w : rec.warnings) {
    if (w.find("scale") != std::string::npos) scale_warnings.push_back(w);
  }
  j["scale_warnings"] = scale_warnings;
  j["warnings"] = rec.warnings;
  if (rec.c3d) {
    const C3dInfo& c = *rec.c3d;
    const char* procs[] = {"intel", "dec", "mips"};
    j["processor"] = procs[int(c.processor)];
    j["storage"] = c.storage == C3dStorage::kFloat ? "float" : "int16";
    j["analog_channels"] = c.analog_channels;
    j["analog_rate_hz"] = c.analog_rate_hz;
    j["header_first_frame"] = c.header_first_frame;
    j["header_last_frame"] = c.header_last_frame;
    j["header_scale"] = c.header_scale;
    j["point_scale"] = c.point_scale;
    j["parameter_block"] = c.parameter_block;
    j["data_start_block"] = c.data_start_block;
    j["invalid_samples"] = c.invalid_samples;
    j["modelled_samples"] = c.modelled_samples;
  }
  json samples = json::array();
  for (const std::string& spec : point_at) {
    size_t colon = spec.find(':');
    char* e1 = nullptr;
    char* e2 = nullptr;
    long long frame = colon == std::string::npos ? -1 : std::strtoll(spec.c_str(), &e1, 10);
    long long point =
        colon == std::string::npos ? -1 : std::strtoll(spec.c_str() + colon + 1, &e2, 10);
    if (colon == std::string::npos || e1 != spec.c_str() + colon || *e2 != '\0' || frame < 1 ||
        point < 0) {
      throw UsageError("--point-at takes FRAME:POINT (1-based frame, 0-based point), got '" + spec +
                       "'");
    }
    if (size_t(frame) > rec.frames || size_t(point) >= rec.markers.size()) {
      throw UsageError("--point-at " + spec + " is outside the recording (" +
                       std::to_string(rec.frames) + " frames, " +
                       std::to_string(rec.markers.size()) + " points)");
    }
    const MarkerTrack& m = rec.markers[size_t(point)];
    size_t f = size_t(frame - 1);
    json s = {{"frame", frame}, {"point", point}, {"label", m.label}, {"valid", m.valid(f)}};
    s["x"] = Finite(m.x[f]);
    s["y"] = Finite(m.y[f]);
    s["z"] = Finite(m.z[f]);
    if (!m.residual.empty() && m.valid(f)) s["residual"] = m.residual[f];
    s["modelled"] = (m.flags[f] & kSampleModelled) != 0;
    samples.push_back(s);
  }
  if (!point_at.empty()) j["samples"] = samples;
  if (json_out) {
    std::cout << j.dump(1) << "\n";
    return kExitOk;
  }
  std::cout << rec.path << "\n  format     " << rec.format;
  if (rec.c3d)
    std::cout << " (" << j["processor"].get<std::string>() << ", "
              << j["storage"].get<std::string>() << ")";
  std::cout << "\n  points     " << rec.markers.size() << "\n  rate_hz    " << rec.rate_hz
            << "\n  frames     " << rec.frames << " (" << j["first_frame"] << " .. "
            << j["last_frame"] << ")\n  units      " << rec.unit << "\n  analog     "
            << j["analog_channels"] << " @ " << j["analog_rate_hz"] << " Hz\n  labels    ";
  for (size_t i = 0; i < labels.size() && i < 20; ++i) std::cout << " " << labels[i];
  if (labels.size() > 20) std::cout << " ... (" << labels.size() << ")";
  for (const std::string& c : columns) std::cout << " " << c;
  std::cout << "\n";
  for (const std::string& w : rec.warnings) std::cout << "  warning: " << w << "\n";
  for (const auto& s : samples) std::cout << "  sample " << s.dump() << "\n";
  return kExitOk;
}

struct SimulateArgs {
  std::string model_file, output;
  std::optional<double> h_m2, h_m1, h_0, h_1, h_2, drift;
  std::vector<std::string> gm, sin;
  double duration_s = 600, rate_hz = 120;
  int markers = 2;
  uint64_t seed = 1;
  std::string storage = "float";
};

std::pair<double, double> ParsePair(const std::string& text, const char* flag) {
  auto parts = report::SplitList(text);
  char* e1 = nullptr;
  char* e2 = nullptr;
  double a = parts.size() == 2 ? std::strtod(parts[0].c_str(), &e1) : 0;
  double b = parts.size() == 2 ? std::strtod(parts[1].c_str(), &e2) : 0;
  if (parts.size() != 2 || *e1 || *e2 || !std::isfinite(a) || !std::isfinite(b)) {
    throw UsageError(std::string(flag) + " takes two numbers A,B, got '" + text + "'");
  }
  return {a, b};
}

int RunSimulate(const SimulateArgs& a) {
  NoiseModel m;
  if (!a.model_file.empty()) {
    std::ifstream in(a.model_file);
    if (!in) throw UsageError("cannot open --model " + a.model_file);
    json j;
    try {
      in >> j;
      m = report::ModelFromJson(j);
    } catch (const std::exception& e) {
      throw UsageError(a.model_file + ": " + e.what());
    }
  }
  if (a.h_m2) m.h_m2 = *a.h_m2;
  if (a.h_m1) m.h_m1 = *a.h_m1;
  if (a.h_0) m.h_0 = *a.h_0;
  if (a.h_1) m.h_1 = *a.h_1;
  if (a.h_2) m.h_2 = *a.h_2;
  if (a.drift) m.drift = *a.drift;
  for (const auto& g : a.gm) {
    auto [qc, tc] = ParsePair(g, "--gm");
    m.gauss_markov.push_back({qc, tc});
  }
  for (const auto& s : a.sin) {
    auto [amp, f0] = ParsePair(s, "--sin");
    m.sinusoids.push_back({amp, f0});
  }
  std::string error;
  if (!m.IsValid(&error)) throw UsageError("model: " + error);
  if (m.gauss_markov.size() > 8 || m.sinusoids.size() > 8)
    throw UsageError("at most 8 GM terms and 8 sinusoids");
  SimulationOptions so;
  so.duration_s = a.duration_s;
  so.rate_hz = a.rate_hz;
  so.markers = a.markers;
  so.seed = a.seed;
  if (!so.IsValid(&error)) throw UsageError(error);
  for (const auto& s : m.sinusoids) {
    if (s.f0_hz > a.rate_hz / 2) {
      throw UsageError("sinusoid f0 " + std::to_string(s.f0_hz) +
                       " Hz is above the Nyquist frequency " + std::to_string(a.rate_hz / 2) +
                       " Hz");
    }
  }
  std::string ext = a.output.size() > 4 ? a.output.substr(a.output.size() - 4) : "";
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".csv" && ext != ".c3d") throw UsageError("-o must name a .csv or .c3d file");
  Recording rec = SimulateRecording(m, so);
  if (ext == ".csv") {
    WriteViconCsv(rec, a.output);
  } else {
    C3dWriteOptions wo;
    if (a.storage == "int16") {
      wo.storage = C3dStorage::kInt16;
      wo.scale = 0.01;  // Vicon's 0.01 mm resolution
    } else if (a.storage != "float") {
      throw UsageError("--storage must be float or int16");
    }
    WriteC3d(rec, a.output, wo);
  }
  std::cerr << "mocapnoise: wrote " << a.output << " (" << rec.markers.size() << " markers, "
            << rec.frames << " frames at " << rec.rate_hz << " Hz)\n";
  return kExitOk;
}

}  // namespace
}  // namespace mocapnoise

int main(int argc, char** argv) {
  using namespace mocapnoise;
#ifdef MOCAPNOISE_WITH_REMOTE
  api::TuneHeapForLargeMessages();
#endif
  CLI::App app{
      "mocapnoise: noise of optical motion-capture systems from static-marker recordings.\n"
      "Allan-family deviations (Stable32-exact) with confidence bounds, Hampel cleaning, PSD\n"
      "lines, noise-model fits and the paper's marker-pair statistics.\n\nExit status: 0 ok, 2 "
      "invalid input or "
      "usage, 1 other failure."};
  std::string version = "mocapnoise ";
  version += kVersion;
  app.set_version_flag("--version", version);
  app.require_subcommand(1);

  CommonInput analyze_in;
  std::string channels, estimators = "oadev", taus = "octave", data_type = "freq", hampel = "1s,5",
                        output;
  double confidence = 0.683;
  bool psd = false, json_out = false, csv_out = false, totdev_bias = false;
  CLI::App* analyze = app.add_subcommand("analyze", "Allan-deviation curves of a recording");
  AddInputOptions(analyze, analyze_in);
  analyze->add_option("--channels", channels,
                      "Comma list: LABEL.x|y|z, LABEL (its 3 axes), dist(A,B), or a column name.\n"
                      "Default: every axis of every marker, plus dist() for exactly two markers");
  analyze
      ->add_option("--estimator", estimators,
                   "Comma list of adev, oadev, mdev, tdev, hdev, ohdev, totdev")
      ->capture_default_str();
  analyze
      ->add_option("--taus", taus,
                   "octave | decade | all | per-decade:N | m:1,2,5,... | s:0.1,1,...")
      ->capture_default_str();
  analyze
      ->add_option("--data-type", data_type,
                   "freq: values are the averaged quantity (positions, the paper's convention);\n"
                   "phase: values are integrated (time error)")
      ->capture_default_str();
  analyze
      ->add_option("--hampel", hampel,
                   "off | WINDOW_S,NSIGMA. Default 1s,5 (unbiased white level);\n"
                   "the paper's 1s,3 biases white-noise AVAR by about -3.4 %")
      ->capture_default_str();
  analyze
      ->add_option("--confidence", confidence,
                   "Two-sided confidence of lo/hi (chi-square, Greenhall EDF)")
      ->capture_default_str();
  analyze->add_flag("--psd", psd, "Welch PSD with automatic line detection per channel");
  analyze->add_flag("--totdev-bias-correction", totdev_bias,
                    "Apply Stable32's TOTDEV bias correction where alpha <= -1");
  analyze->add_flag("--json", json_out, "JSON (schema mocapnoise.analysis/1)");
  analyze->add_flag("--csv", csv_out, "CSV, one row per channel, estimator and tau");
  analyze->add_option("-o,--output", output, "Write to FILE instead of standard output");
  FitArgs fit_args;
  analyze
      ->add_option("--fit", fit_args.fit,
                   "Noise-model fit per channel: auto|varpro (variable projection, the default\n"
                   "method), sa-aco (the paper's annealing + ACO_R), lm (OLS baseline), none")
      ->capture_default_str();
  analyze->add_option("--gm", fit_args.gm,
                      "Force K Gauss-Markov terms (0..4); default: choose by BIC");
  analyze->add_option("--sin", fit_args.sin,
                      "Force J sinusoids (0..2), seeded from PSD lines; default: BIC");
  analyze
      ->add_option("--weights", fit_args.weights,
                   "edf: Gamma deviance with EDF weights (maximum likelihood); paper: Eq. 13\n"
                   "relative least squares; ols: ordinary least squares")
      ->capture_default_str();
  analyze
      ->add_option("--bootstrap", fit_args.bootstrap,
                   "Parametric bootstrap replicates for 95 % intervals (0 = none)")
      ->capture_default_str();
  analyze->add_option("--seed", fit_args.seed, "Seed of the bootstrap and of sa-aco")
      ->capture_default_str();
  analyze->add_option("--plot", fit_args.plot,
                      "Write an SVG plot (one panel per channel) to FILE.svg");

  CommonInput inspect_in;
  bool inspect_json = false;
  std::vector<std::string> point_at;
  CLI::App* inspect = app.add_subcommand("inspect", "What a reader found in a recording");
  AddInputOptions(inspect, inspect_in);
  inspect->add_flag("--json", inspect_json, "JSON output");
  inspect->add_option("--point-at", point_at,
                      "FRAME:POINT (1-based frame, 0-based point); repeatable");

  SimulateArgs sim;
  CLI::App* simulate = app.add_subcommand(
      "simulate", "Synthetic static-marker recording from noise coefficients (METHOD §5)");
  simulate->add_option(
      "--model", sim.model_file,
      "JSON model (fit output, or {\"h_0\":..,\"gauss_markov\":[{\"qc\":..,\"tc_s\":..}],...});\n"
      "flags below override its fields");
  simulate->add_option("--h_m2,--hm2", sim.h_m2, "Random walk h_-2 (mm^2/s)");
  simulate->add_option("--h_m1,--hm1", sim.h_m1, "Flicker h_-1 (mm^2)");
  simulate->add_option("--h0,--h_0", sim.h_0, "White h_0 (mm^2 s)");
  simulate->add_option("--h1,--h_1", sim.h_1, "Blue h_1 (mm^2 s^2)");
  simulate->add_option("--h2,--h_2", sim.h_2, "Violet h_2 (mm^2 s^3)");
  simulate->add_option("--drift", sim.drift, "Linear drift R (mm/s)");
  simulate->add_option("--gm", sim.gm, "Gauss-Markov term QC,TC (q_c mm/s^0.5, T_c s); repeatable");
  simulate->add_option("--sin", sim.sin, "Sinusoid A,F0 (peak amplitude mm, Hz); repeatable");
  simulate->add_option("--duration", sim.duration_s, "Length in s")->capture_default_str();
  simulate->add_option("--rate", sim.rate_hz, "Sample rate in Hz")->capture_default_str();
  simulate->add_option("--markers", sim.markers, "Number of markers (each axis independent)")
      ->capture_default_str();
  simulate->add_option("--seed", sim.seed, "Random seed (same output on every platform)")
      ->capture_default_str();
  simulate->add_option("--storage", sim.storage, "C3D storage: float or int16 (0.01 mm)")
      ->capture_default_str();
  simulate->add_option("-o,--output", sim.output, "FILE.csv (Vicon Trajectories) or FILE.c3d")
      ->required();

#ifdef MOCAPNOISE_WITH_REMOTE
  // Remote commands (a mocapnoised server). The analysis options of submit and stream take the
  // words of `analyze`, so a remote job computes what a local run would.
  cli::RemoteOptions remote;
  auto add_spec_options = [](CLI::App* cmd, report::SpecArgs& s) {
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
  };
  cli::SubmitArgs submit_args;
  CLI::App* submit = app.add_subcommand(
      "submit",
      "Upload a recording to a mocapnoised and queue its analysis (exit 0 ok, 2 invalid "
      "input, 3 job failed, 4 unreachable/unauthenticated, 5 server busy)");
  submit->add_option("FILE", submit_args.path, "Recording (C3D, CSV, TRC, series)")->required();
  submit->add_option("--format", submit_args.format, "auto|c3d|csv|trc|series")
      ->capture_default_str();
  submit->add_option("--rate", submit_args.rate_hz, "Sample rate in Hz (plain CSV and series)");
  submit->add_option("--room", submit_args.room, "Room (default: the token's room)");
  submit->add_option("--label", submit_args.labels, "KEY=VALUE label; repeatable");
  submit->add_option("--request-id", submit_args.request_id,
                     "Idempotency key (default: derived from the file and the request, so the "
                     "same submission twice is one job)");
  submit->add_flag("--wait", submit_args.wait, "Wait for the analysis and print its result");
  submit->add_option("--wait-timeout", submit_args.wait_timeout_s, "Give up waiting after S s");
  submit->add_flag("--json", submit_args.json,
                   "JSON: the job, or with --wait the result in the analyze --json schema");
  add_spec_options(submit, submit_args.spec);
  cli::AddRemoteOptions(submit, remote);

  cli::StreamArgs stream_args;
  CLI::App* stream = app.add_subcommand(
      "stream", "Send a recording's frames (or CSV frames on stdin) as live samples");
  stream->add_option("FILE", stream_args.path, "Recording, or - for x,y,z,... rows on stdin")
      ->required();
  stream->add_option("--format", stream_args.format, "auto|c3d|csv|trc")->capture_default_str();
  stream->add_option("--rate", stream_args.rate_hz, "Sample rate in Hz (stdin, plain CSV)");
  stream->add_option("--markers", stream_args.markers, "Marker names of stdin columns")
      ->delimiter(',');
  stream->add_option("--room", stream_args.room, "Room (default: the token's room)");
  stream->add_option("--name", stream_args.name, "Name shown for the job");
  stream->add_option("--label", stream_args.labels, "KEY=VALUE label; repeatable");
  stream->add_option("--request-id", stream_args.request_id, "Idempotency key (default random)");
  stream
      ->add_option("--batch", stream_args.batch_frames,
                   "Frames per message (fewer when that many would exceed the server's 4 MiB "
                   "message limit)")
      ->capture_default_str()
      ->check(CLI::Range(1, 20000));
  stream->add_flag("--realtime", stream_args.realtime, "Pace the frames at the recording rate");
  stream->add_flag("--wait", stream_args.wait, "Wait for the analysis and print its result");
  stream->add_flag("--json", stream_args.json, "JSON output");
  add_spec_options(stream, stream_args.spec);
  cli::AddRemoteOptions(stream, remote);

  cli::WatchDirArgs watch_dir_args;
  CLI::App* watch_dir = app.add_subcommand(
      "watch-dir",
      "Post-capture hook: submit each new, completely written file in DIR once (also across "
      "restarts)");
  watch_dir->add_option("DIR", watch_dir_args.dir, "Directory the capture software exports to")
      ->required();
  watch_dir->add_option("--pattern", watch_dir_args.pattern, "Glob on file names")
      ->capture_default_str();
  watch_dir
      ->add_option("--settle", watch_dir_args.settle_s,
                   "Seconds a file's size and mtime must stay unchanged before it is sent")
      ->capture_default_str();
  watch_dir->add_option("--interval", watch_dir_args.interval_s, "Seconds between scans")
      ->capture_default_str();
  watch_dir->add_option("--state-file", watch_dir_args.state_file,
                        "Where submitted files are remembered (default "
                        "DIR/.mocapnoise-submitted.jsonl)");
  watch_dir->add_flag("--once", watch_dir_args.once, "One pass over DIR, then exit");
  watch_dir->add_flag("--json", watch_dir_args.json, "One JSON job per line");
  watch_dir->add_option("--format", watch_dir_args.submit.format, "auto|c3d|csv|trc|series")
      ->capture_default_str();
  watch_dir->add_option("--rate", watch_dir_args.submit.rate_hz, "Sample rate in Hz");
  watch_dir->add_option("--room", watch_dir_args.submit.room, "Room (default: the token's)");
  watch_dir->add_option("--label", watch_dir_args.submit.labels,
                        "KEY=VALUE for every file; repeatable (FILE.labels adds per-file ones)");
  add_spec_options(watch_dir, watch_dir_args.submit.spec);
  cli::AddRemoteOptions(watch_dir, remote);

  std::string job_name;
  bool remote_json = false, remote_csv = false;
  std::string result_plot, list_room, list_state, list_label, health_service;
  int list_limit = 100;
  auto job_command = [&](const char* name, const char* help) {
    CLI::App* cmd = app.add_subcommand(name, help);
    cmd->add_option("JOB", job_name, "jobs/ID (or just ID)")->required();
    cmd->add_flag("--json", remote_json, "JSON output");
    cli::AddRemoteOptions(cmd, remote);
    return cmd;
  };
  CLI::App* status = job_command("status", "Show a job");
  CLI::App* watch = job_command("watch", "Follow a job's progress until it ends");
  CLI::App* result = job_command("result", "Print a finished job's result");
  result->add_flag("--csv", remote_csv, "CSV, as analyze --csv");
  result->add_option("--plot", result_plot, "Write an SVG plot to FILE.svg");
  CLI::App* cancel = job_command("cancel", "Cancel a job (best effort)");
  CLI::App* list = app.add_subcommand("list", "List jobs, newest first");
  list->add_option("--room", list_room, "Room (admin tokens; others see their own room)");
  list->add_option("--state", list_state, "QUEUED|RUNNING|SUCCEEDED|FAILED|CANCELLED|RECEIVING");
  list->add_option("--label", list_label, "KEY=VALUE");
  list->add_option("--limit", list_limit, "At most N jobs")->capture_default_str();
  list->add_flag("--json", remote_json, "JSON array of jobs");
  cli::AddRemoteOptions(list, remote);
  CLI::App* server_status = app.add_subcommand("server-status", "Version, queue and workers");
  server_status->add_flag("--json", remote_json, "JSON output");
  cli::AddRemoteOptions(server_status, remote);
  CLI::App* health = app.add_subcommand(
      "health", "grpc.health.v1 check; exit 0 when SERVING (Docker/Kubernetes health checks)");
  health->add_option("--service", health_service,
                     "Service name (default \"\": the whole server; "
                     "mocapnoise.v1.NoiseAnalysisService for readiness)");
  cli::AddRemoteOptions(health, remote);
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    if (analyze->parsed()) {
      return RunAnalyze(analyze_in, channels, estimators, taus, data_type, hampel, confidence, psd,
                        json_out, csv_out, totdev_bias, output, fit_args);
    }
    if (simulate->parsed()) return RunSimulate(sim);
#ifdef MOCAPNOISE_WITH_REMOTE
    if (job_name.find('/') == std::string::npos && !job_name.empty()) job_name = "jobs/" + job_name;
    if (submit->parsed()) return cli::RunSubmit(remote, submit_args);
    if (stream->parsed()) return cli::RunStream(remote, stream_args);
    if (watch_dir->parsed()) return cli::RunWatchDir(remote, watch_dir_args);
    if (status->parsed()) return cli::RunStatus(remote, job_name, remote_json);
    if (watch->parsed()) return cli::RunWatch(remote, job_name, remote_json);
    if (result->parsed()) {
      return cli::RunResult(remote, job_name, remote_json, remote_csv, result_plot);
    }
    if (cancel->parsed()) return cli::RunCancel(remote, job_name, remote_json);
    if (list->parsed()) {
      return cli::RunList(remote, list_room, list_state, list_label, list_limit, remote_json);
    }
    if (server_status->parsed()) return cli::RunServerStatus(remote, remote_json);
    if (health->parsed()) return cli::RunHealth(remote, health_service);
#endif
    return RunInspect(inspect_in, inspect_json, point_at);
  } catch (const InputError& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {  // UsageError, or a request the core cannot take
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 1;
  }
}
