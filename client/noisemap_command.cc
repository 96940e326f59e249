// `mocapnoise noisemap`: how the noise varies across the volume (mocapnoise/noise_map.h): the
// static markers of one recording, or of several made at different places, each analysed and
// drawn at its mean position; the spread and the worst place.

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <utility>

#include "exit_codes.h"
#include "local_commands.h"
#include "local_input.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/noise_map.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/noise_map_json.h"
#include "mocapnoise/report/spec_args.h"
#include "output_args.h"
#include "plot/plot_map.h"

namespace mocapnoise::cli {

namespace {

struct NoiseMapArgs {
  std::vector<std::string> files;
  CommonInput in;
  report::SpecArgs spec;
  std::string at = "tau0";
  std::string cameras;
  OutputArgs out;
};

// "tau0" or a comma list of seconds; tau0 is 1 / the first recording's rate.
std::vector<double> ParseTaus(const std::string& text, double rate_hz) {
  std::vector<double> taus;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    if (item == "tau0") {
      taus.push_back(1 / rate_hz);
      continue;
    }
    size_t used = 0;
    double v = NAN;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !(v > 0) || !std::isfinite(v)) {
      throw UsageError("--at: expected tau0 or taus in s, comma-separated (got '" +
                       report::Escaped(item) + "')");
    }
    taus.push_back(v);
  }
  if (taus.empty()) throw UsageError("--at: expected at least one tau");
  return taus;
}

// A camera farther than this from the origin on any axis is a typo or a unit slip (m for mm):
// 100 m is larger than any capture volume.
constexpr double kMaxCameraCoordinateMm = 1e5;

// CSV rows "x,y,z" in mm (a header row and a leading name column are allowed); every
// coordinate finite and within +-kMaxCameraCoordinateMm.
std::vector<std::array<double, 3>> ReadCameras(const std::string& path) {
  std::vector<std::array<double, 3>> cams;
  std::ifstream in(path);
  if (!in) throw InputError(path, FilePosition::None(), "a readable camera file", "none");
  std::string line;
  for (uint64_t n = 1; std::getline(in, line); ++n) {
    std::vector<double> v;
    std::vector<std::pair<size_t, std::string>> cell;  // each number's 1-based field, text
    std::stringstream s(line);
    bool text = false;
    size_t field = 0;
    for (std::string f; std::getline(s, f, ',');) {
      ++field;
      try {
        size_t used = 0;
        v.push_back(std::stod(f, &used));
        cell.emplace_back(field, f);
        if (used != f.size() && f.find_first_not_of(" \r", used) != std::string::npos) text = true;
      } catch (const std::exception&) {
        text = true;
      }
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // a blank line
    // A header has no three numbers; "camA,3000,3000,2500" is a named camera, not a header.
    if (n == 1 && text && v.size() < 3) continue;
    if (v.size() < 3 || v.size() > 4 || (text && v.size() != 3)) {
      throw InputError(path, FilePosition::Line(n),
                       "a camera row x,y,z in mm (optionally after a name)", "'" + line + "'");
    }
    const size_t first = v.size() - 3;
    for (size_t i = first; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || std::abs(v[i]) > kMaxCameraCoordinateMm) {
        const std::string axis(1, "xyz"[i - first]);
        throw InputError(path, FilePosition::Line(n),
                         "camera coordinates in mm, finite and within +-1e5 mm (100 m)",
                         "'" + report::Escaped(cell[i].second) + "' in cell " +
                             std::to_string(cell[i].first) + " (" + axis + ")");
      }
    }
    cams.push_back({v[first], v[first + 1], v[first + 2]});
  }
  return cams;
}

std::string Position(const std::array<double, 3>& p) {
  std::ostringstream s;
  // + 0.0 and rounding first: no "-0.0" for a coordinate a hair below zero.
  const auto tenth = [](double v) { return std::round(v * 10) / 10 + 0.0; };
  s << std::fixed << std::setprecision(1) << tenth(p[0]) << ", " << tenth(p[1]) << ", "
    << tenth(p[2]);
  return s.str();
}

std::string Fixed(double v) {
  std::ostringstream s;
  s << std::setprecision(3) << v;
  return s.str();
}

void WriteTable(const NoiseMap& map, std::ostream& out) {
  out << "noise map: " << map.places.size() << " places, " << map.estimator << " (" << map.unit
      << ")\n\n";
  out << "  " << std::left << std::setw(24) << "place" << std::setw(30) << "mean x, y, z (mm)";
  for (double t : map.taus_s) out << std::setw(14) << ("tau " + Fixed(t) + " s");
  out << (map.h_0 ? "h_0 (mm2 s)   h_-2 (mm2/s)" : "") << "\n";
  for (const NoiseMapPlace& p : map.places) {
    out << "  " << std::setw(24) << report::Escaped(p.label) << std::setw(30)
        << Position(p.mean_mm);
    for (double d : p.adev_mm) out << std::setw(14) << Fixed(d);
    if (p.h_0) out << std::setw(14) << Fixed(*p.h_0) << Fixed(*p.h_m2);
    out << "\n";
  }
  out << "\n";
  for (size_t t = 0; t < map.taus_s.size(); ++t) {
    const NoiseMapSpread& s = map.adev[t];
    if (!(s.max > 0)) {  // as report::SpreadWords: no place to name
      out << "tau " << Fixed(map.taus_s[t]) << " s: " << report::SpreadWords(s, map, map.estimator)
          << "\n";
      continue;
    }
    out << "tau " << Fixed(map.taus_s[t]) << " s: " << Fixed(s.min) << " to " << Fixed(s.max) << " "
        << map.unit << " (x" << Fixed(s.ratio) << ", median " << Fixed(s.median)
        << "); worst place: " << report::Escaped(map.places[s.worst].label) << " at ("
        << Position(map.places[s.worst].mean_mm) << ") mm\n";
  }
  if (map.h_0) {
    out << "h_0: " << report::SpreadWords(*map.h_0, map, "h_0")
        << "; h_-2: " << report::SpreadWords(*map.h_m2, map, "h_-2") << "\n";
  }
}

// As analyze's (recording_options.h): with --strict, 6 when a recording is not static (unless
// --allow-motion), else 7 when the map is not complete; stderr says why.
int StrictExitCode(const NoiseMap& map, bool strict) {
  if (!strict) return kExitOk;
  for (const auto& [path, check] : map.static_checks) {
    if (check.verdict == StaticVerdict::kNotStatic && !check.allow_motion) {
      std::cerr << "mocapnoise: " << report::Escaped(path) << ": exit " << kExitNotStatic
                << ": not static: " << report::Escaped(check.reason)
                << " (--allow-motion if the motion is expected)\n";
      return kExitNotStatic;
    }
  }
  if (!map.incomplete.empty()) {
    std::cerr << "mocapnoise: exit " << kExitWarnings << ": --strict: " << map.incomplete.size()
              << " gap(s) in the map, first " << report::Escaped(map.incomplete.front()) << "\n";
    return kExitWarnings;
  }
  return kExitOk;
}

int RunNoiseMap(const NoiseMapArgs& a) {
  const AnalysisSpec spec = report::BuildSpec(a.spec);
  // The camera file first: a bad row fails before the analysis, not after it.
  std::vector<std::array<double, 3>> cameras_mm;
  if (!a.cameras.empty()) cameras_mm = ReadCameras(a.cameras);
  std::vector<Recording> recs;
  for (const std::string& path : a.files) {
    ReadOptions o = a.in.Options();
    report::ApplyReadArgs(a.spec, o);
    o.residuals = false;
    recs.push_back(ReadRecording(path, o));
  }
  ProgressSink sink;
  NoiseMap map = MapNoise(recs, spec, ParseTaus(a.at, recs.front().rate_hz), sink);
  map.cameras_mm = cameras_mm;
  for (const std::string& w : map.warnings)
    std::cerr << "mocapnoise: " << report::Escaped(w) << "\n";
  if (!a.out.plot.empty()) {
    OutputArgs file;
    file.output = a.out.plot;
    WriteOutput(file, [&](std::ostream& svg) { svg << plot::NoiseMapSvg(map, 0); });
    std::cerr << "mocapnoise: wrote " << a.out.plot << "\n";
  }
  WriteOutput(a.out, [&](std::ostream& out) {
    if (a.out.json) {
      out << report::NoiseMapToJson(map).dump(1) << "\n";
    } else {
      WriteTable(map, out);
    }
  });
  return StrictExitCode(map, a.out.strict);
}

}  // namespace

void AddNoiseMapCommand(CLI::App& app, CommandTable& commands) {
  auto a = std::make_shared<NoiseMapArgs>();
  CLI::App* cmd = app.add_subcommand(
      "noisemap",
      "Noise across the volume: every static marker's ADEV (and fitted h_0, h_-2) at its mean "
      "position, the spread and the worst place; --plot draws x-y and x-z views");
  cmd->add_option("FILE", a->files,
                  "Static recordings: one with many markers spread over the volume, or several "
                  "made at different places")
      ->required();
  AddReadOptions(cmd, a->in);
  cmd->add_option("--at", a->at, "Taus of the map: tau0 and/or seconds, comma-separated")
      ->capture_default_str();
  cmd->add_option("--estimator", a->spec.estimators,
                  "adev, oadev, mdev, tdev, hdev, ohdev or totdev")
      ->capture_default_str();
  cmd->add_option("--hampel", a->spec.hampel, "off | WINDOW_S,NSIGMA (as for analyze)")
      ->capture_default_str();
  cmd->add_option("--fit", a->spec.fit,
                  "Fit each axis (auto|varpro|sa-aco|lm|none) to report h_0 and h_-2 per place")
      ->capture_default_str();
  cmd->add_option("--seed", a->spec.seed, "Seed of the fit's bootstrap")->capture_default_str();
  cmd->add_flag("--allow-motion", a->spec.allow_motion,
                "The markers may move: a not_static verdict is no warning and no exit status 6");
  cmd->add_option("--static-limit", a->spec.static_limit_mm,
                  "Movement (mm, 0.1 s block medians) above which a recording is not_static")
      ->capture_default_str();
  cmd->add_flag("--strict", a->out.strict,
                "Exit 6 when a recording is not static, and 7 when a marker was left out of the "
                "map or a C3D model output was skipped");
  cmd->add_option("--cameras", a->cameras,
                  "CSV of camera positions (x,y,z in mm, a row each, optionally after a name; "
                  "finite and within +-1e5 mm) drawn on the views");
  cmd->add_flag("--json", a->out.json, "JSON (schema mocapnoise.noise_map/1)");
  cmd->add_option("-o,--output", a->out.output,
                  "Write to FILE instead of standard output (replaced whole when complete)");
  cmd->add_option("--plot", a->out.plot, "FILE.svg: the plan (x-y) and side (x-z) views");
  commands.Add(cmd, [a] { return RunNoiseMap(*a); });
}

}  // namespace mocapnoise::cli
