// `mocapnoise inspect`: what a reader found in a recording (header, labels, C3D details, and
// single samples on request).

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "exit_codes.h"
#include "local_commands.h"
#include "local_input.h"

namespace mocapnoise::cli {

namespace {

using nlohmann::json;

struct InspectArgs {
  CommonInput in;
  bool json_out = false;
  std::vector<std::string> point_at;  // FRAME:POINT
};

json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::vector<std::string> MarkerLabels(const Recording& rec) {
  std::vector<std::string> labels;
  for (const MarkerTrack& m : rec.markers) labels.push_back(m.label);
  return labels;
}

std::vector<std::string> ColumnNames(const Recording& rec) {
  std::vector<std::string> columns;
  for (const SignalColumn& c : rec.columns) columns.push_back(c.name);
  return columns;
}

json RecordingJson(const Recording& rec) {
  json j;
  j["path"] = rec.path;
  j["format"] = RecordingFormatName(rec.format);
  j["rate_hz"] = rec.rate_hz;
  j["frames"] = rec.frames;
  j["points"] = rec.markers.size();
  j["units"] = rec.unit;
  j["first_frame"] = rec.first_frame_number;
  j["last_frame"] = rec.frames ? rec.first_frame_number + rec.frames - 1 : 0;
  j["labels"] = MarkerLabels(rec);
  j["columns"] = ColumnNames(rec);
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
  return j;
}

// The sample of one --point-at FRAME:POINT (1-based frame, 0-based point).
json PointSample(const Recording& rec, const std::string& spec) {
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
                     std::to_string(rec.frames) + " frames, " + std::to_string(rec.markers.size()) +
                     " points)");
  }
  const MarkerTrack& m = rec.markers[size_t(point)];
  size_t f = size_t(frame - 1);
  json s = {{"frame", frame}, {"point", point}, {"label", m.label}, {"valid", m.valid(f)}};
  s["x"] = Finite(m.x[f]);
  s["y"] = Finite(m.y[f]);
  s["z"] = Finite(m.z[f]);
  if (!m.residual.empty() && m.valid(f)) s["residual"] = m.residual[f];
  s["modelled"] = (m.flags[f] & kSampleModelled) != 0;
  return s;
}

void PrintSummary(const Recording& rec, const json& j, const json& samples) {
  const std::vector<std::string> labels = MarkerLabels(rec);
  std::cout << rec.path << "\n  format     " << RecordingFormatName(rec.format);
  if (rec.c3d)
    std::cout << " (" << j["processor"].get<std::string>() << ", "
              << j["storage"].get<std::string>() << ")";
  std::cout << "\n  points     " << rec.markers.size() << "\n  rate_hz    " << rec.rate_hz
            << "\n  frames     " << rec.frames << " (" << j["first_frame"] << " .. "
            << j["last_frame"] << ")\n  units      " << rec.unit << "\n  analog     "
            << j["analog_channels"] << " @ " << j["analog_rate_hz"] << " Hz\n  labels    ";
  for (size_t i = 0; i < labels.size() && i < 20; ++i) std::cout << " " << labels[i];
  if (labels.size() > 20) std::cout << " ... (" << labels.size() << ")";
  for (const std::string& c : ColumnNames(rec)) std::cout << " " << c;
  std::cout << "\n";
  for (const std::string& w : rec.warnings) std::cout << "  warning: " << w << "\n";
  for (const auto& s : samples) std::cout << "  sample " << s.dump() << "\n";
}

int RunInspect(const InspectArgs& a) {
  ReadOptions read = a.in.Options();
  read.model_outputs = true;  // every stored point, so --point-at indexes the file's points
  Recording rec = ReadRecording(a.in.path, read);
  json j = RecordingJson(rec);
  json samples = json::array();
  for (const std::string& spec : a.point_at) samples.push_back(PointSample(rec, spec));
  if (!a.point_at.empty()) j["samples"] = samples;
  if (a.json_out) {
    std::cout << j.dump(1) << "\n";
  } else {
    PrintSummary(rec, j, samples);
  }
  return kExitOk;
}

}  // namespace

void AddInspectCommand(CLI::App& app, CommandTable& commands) {
  auto a = std::make_shared<InspectArgs>();
  CLI::App* inspect = app.add_subcommand("inspect", "What a reader found in a recording");
  AddInputOptions(inspect, a->in);
  inspect->add_flag("--json", a->json_out, "JSON output");
  inspect->add_option("--point-at", a->point_at,
                      "FRAME:POINT (1-based frame, 0-based point); repeatable");
  commands.Add(inspect, [a] { return RunInspect(*a); });
}

}  // namespace mocapnoise::cli
