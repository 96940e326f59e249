// mocapnoise: the command-line client. Local subcommands `analyze` and `inspect`.
// Exit status: 0 success, 2 invalid input or usage (message on stderr), 1 other failure.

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

namespace mocapnoise {
namespace {

using nlohmann::json;

constexpr int kExitOk = 0, kExitFailure = 1, kExitUsage = 2;

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Splits on commas that are not inside parentheses, so dist(A,B) stays whole.
std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  for (char c : s) {
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (c == ',' && depth == 0) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Num(double v, int precision = 5) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*e", precision - 1, v);
  return buf;
}

json ToJson(const AnalysisResult& r) {
  json j;
  j["schema"] = "mocapnoise.analysis/1";
  j["input"] = {{"path", r.path},       {"format", r.format},   {"frames", r.frames},
                {"rate_hz", r.rate_hz}, {"markers", r.markers}, {"unit", r.unit}};
  j["warnings"] = r.warnings;
  json channels = json::array();
  for (const ChannelResult& c : r.channels) {
    json ch = {{"name", c.name},
               {"unit", c.unit},
               {"samples", c.samples},
               {"valid", c.valid},
               {"hampel_replaced", c.hampel_replaced},
               {"data_type", std::string(DataTypeName(c.data_type))}};
    json curves = json::object();
    for (const auto& [e, points] : c.curves) {
      json arr = json::array();
      for (const DeviationPoint& p : points) {
        arr.push_back({{"m", p.m},
                       {"tau_s", p.tau_s},
                       {"dev", p.dev},
                       {"terms", p.terms},
                       {"edf", Finite(p.edf)},
                       {"alpha", p.alpha},
                       {"alpha_identified", p.alpha_identified},
                       {"lo", Finite(p.lo)},
                       {"hi", Finite(p.hi)},
                       {"bias_corrected", p.bias_corrected}});
      }
      curves[std::string(EstimatorName(e))] = arr;
    }
    ch["curves"] = curves;
    if (c.psd) {
      json peaks = json::array();
      for (const SpectralPeak& p : c.psd->peaks) {
        peaks.push_back(
            {{"f_hz", p.f_hz}, {"amplitude", p.amplitude}, {"significance", p.significance}});
      }
      ch["psd"] = {{"df_hz", c.psd->df_hz}, {"segments", c.psd->segments}, {"peaks", peaks}};
    } else {
      ch["psd"] = nullptr;
    }
    channels.push_back(ch);
  }
  j["channels"] = channels;
  if (r.pair) {
    const PairStats& p = *r.pair;
    j["pair"] = {{"markers", {p.marker_a, p.marker_b}},
                 {"axis", std::string(1, p.axis)},
                 {"samples", p.samples},
                 {"mu1", p.mu1},
                 {"sigma1", p.sigma1},
                 {"mu2", p.mu2},
                 {"sigma2", p.sigma2},
                 {"cov12", p.cov12},
                 {"rho12", p.rho12},
                 {"mu_L", p.mu_L},
                 {"sigma_L", p.sigma_L},
                 {"mu_e", p.mu_e},
                 {"sigma_A1", p.sigma_A1},
                 {"sigma_A2", p.sigma_A2},
                 {"sigma_B", p.sigma_B},
                 {"sigma_C", p.sigma_C}};
  } else {
    j["pair"] = nullptr;
  }
  return j;
}

void WriteTable(const AnalysisResult& r, std::ostream& out) {
  out << r.path << ": " << r.format << ", " << r.frames << " frames at " << r.rate_hz << " Hz, "
      << r.markers.size() << " marker(s)\n";
  for (const std::string& w : r.warnings) out << "warning: " << w << "\n";
  for (const ChannelResult& c : r.channels) {
    out << "\n"
        << c.name << "  [" << (c.unit.empty() ? "unit" : c.unit) << ", "
        << DataTypeName(c.data_type) << "-type, " << c.valid << "/" << c.samples
        << " valid, Hampel replaced " << c.hampel_replaced << "]\n";
    for (const auto& [e, points] : c.curves) {
      char line[256];
      std::snprintf(line, sizeof line, "  %10s %12s %12s %12s %12s %10s %10s %5s\n", "m", "tau_s",
                    std::string(EstimatorName(e)).c_str(), "lo", "hi", "terms", "edf", "alpha");
      out << line;
      for (const DeviationPoint& p : points) {
        std::snprintf(line, sizeof line, "  %10lld %12s %12s %12s %12s %10lld %10.4g %5d\n",
                      static_cast<long long>(p.m), Num(p.tau_s).c_str(), Num(p.dev).c_str(),
                      Num(p.lo).c_str(), Num(p.hi).c_str(), static_cast<long long>(p.terms), p.edf,
                      p.alpha);
        out << line;
      }
    }
    if (c.psd) {
      out << "  PSD: " << c.psd->segments << " segments, df " << Num(c.psd->df_hz, 3) << " Hz, "
          << c.psd->peaks.size() << " line(s)";
      for (const SpectralPeak& p : c.psd->peaks) {
        out << "\n    f " << Num(p.f_hz) << " Hz  amplitude " << Num(p.amplitude) << "  x"
            << Num(p.significance, 3) << " over floor";
      }
      out << "\n";
    }
  }
  if (r.pair) {
    const PairStats& p = *r.pair;
    out << "\npair " << p.marker_a << "/" << p.marker_b << " along " << p.axis << " (" << p.samples
        << " frames): mu1 " << p.mu1 << " sigma1 " << p.sigma1 << " mu2 " << p.mu2 << " sigma2 "
        << p.sigma2 << " cov12 " << p.cov12 << " rho12 " << p.rho12 << "\n  mu_L " << p.mu_L
        << " sigma_L " << p.sigma_L << " mu_e " << p.mu_e << " sigma_A1 " << p.sigma_A1
        << " sigma_A2 " << p.sigma_A2 << " sigma_B " << p.sigma_B << " sigma_C " << p.sigma_C
        << "\n";
  }
}

void WriteCsv(const AnalysisResult& r, std::ostream& out) {
  out << "channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha\n";
  out.precision(10);
  for (const ChannelResult& c : r.channels) {
    for (const auto& [e, points] : c.curves) {
      for (const DeviationPoint& p : points) {
        out << c.name << "," << EstimatorName(e) << "," << p.m << "," << p.tau_s << "," << p.dev
            << "," << p.lo << "," << (std::isfinite(p.hi) ? std::to_string(p.hi) : "") << ","
            << p.terms << "," << p.edf << "," << p.alpha << "\n";
      }
    }
  }
}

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

int RunAnalyze(const CommonInput& in, const std::string& channels, const std::string& estimators,
               const std::string& taus, const std::string& data_type, const std::string& hampel,
               double confidence, bool psd, bool json_out, bool csv_out, bool totdev_bias,
               const std::string& output) {
  AnalysisSpec spec;
  if (!channels.empty()) spec.channels = SplitList(channels);
  spec.estimators.clear();
  for (const std::string& e : SplitList(estimators)) {
    auto est = ParseEstimator(e);
    if (!est)
      throw UsageError("--estimator: unknown estimator '" + e +
                       "' (use adev, oadev, mdev, tdev, hdev, ohdev, totdev)");
    spec.estimators.push_back(*est);
  }
  std::string error;
  auto grid = TauGrid::Parse(taus, &error);
  if (!grid) throw UsageError("--taus: " + error);
  spec.taus = *grid;
  if (data_type == "freq" || data_type == "frequency") {
    spec.data_type = DataType::kFrequency;
  } else if (data_type == "phase") {
    spec.data_type = DataType::kPhase;
  } else {
    throw UsageError("--data-type must be freq or phase (got '" + data_type + "')");
  }
  if (hampel == "off") {
    spec.hampel.enabled = false;
  } else {
    auto parts = SplitList(hampel);
    std::string w = parts.size() == 2 ? parts[0] : "";
    if (!w.empty() && w.back() == 's') w.pop_back();
    char* end = nullptr;
    double window = parts.size() == 2 ? std::strtod(w.c_str(), &end) : 0;
    bool ok = parts.size() == 2 && end && *end == '\0';
    double nsig = ok ? std::strtod(parts[1].c_str(), &end) : 0;
    ok = ok && end && *end == '\0';
    if (!ok)
      throw UsageError("--hampel must be off or WINDOW_S,NSIGMA (e.g. 1s,5 or 1,3), got '" +
                       hampel + "'");
    spec.hampel.window_s = window;
    spec.hampel.nsigma = nsig;
  }
  spec.curve.confidence = confidence;
  spec.curve.totdev_bias_correction = totdev_bias;
  spec.psd = psd;
  if (!spec.IsValid(&error)) throw UsageError(error);
  if (json_out && csv_out) throw UsageError("give --json or --csv, not both");

  Recording rec = ReadRecording(in.path, in.Options());
  ProgressSink sink;
  AnalysisResult result = Analyze(rec, spec, sink);
  std::ofstream file;
  std::ostream* out = OpenOutput(output, file);
  if (json_out) {
    *out << ToJson(result).dump(1) << "\n";
  } else if (csv_out) {
    WriteCsv(result, *out);
  } else {
    WriteTable(result, *out);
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

}  // namespace
}  // namespace mocapnoise

int main(int argc, char** argv) {
  using namespace mocapnoise;
  CLI::App app{
      "mocapnoise: noise of optical motion-capture systems from static-marker recordings.\n"
      "Allan-family deviations (Stable32-exact) with confidence bounds, Hampel cleaning, PSD\n"
      "lines and the paper's marker-pair statistics.\n\nExit status: 0 ok, 2 invalid input or "
      "usage, 1 other failure."};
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

  CommonInput inspect_in;
  bool inspect_json = false;
  std::vector<std::string> point_at;
  CLI::App* inspect = app.add_subcommand("inspect", "What a reader found in a recording");
  AddInputOptions(inspect, inspect_in);
  inspect->add_flag("--json", inspect_json, "JSON output");
  inspect->add_option("--point-at", point_at,
                      "FRAME:POINT (1-based frame, 0-based point); repeatable");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    if (analyze->parsed()) {
      return RunAnalyze(analyze_in, channels, estimators, taus, data_type, hampel, confidence, psd,
                        json_out, csv_out, totdev_bias, output);
    }
    return RunInspect(inspect_in, inspect_json, point_at);
  } catch (const InputError& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mocapnoise: " << e.what() << "\n";
    return 1;
  }
}
