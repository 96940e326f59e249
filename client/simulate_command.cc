// `mocapnoise simulate`: a synthetic static-marker recording with known noise coefficients
// (docs/method.md §5), written as Vicon CSV or C3D; with --family, one recording per member of
// a JSON list of coefficient sets (a study with known truth, README "Comparing camera setups").

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "exit_codes.h"
#include "local_commands.h"
#include "local_input.h"
#include "mocapnoise/report/model_json.h"
#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise::cli {

namespace {

struct SimulateArgs {
  std::string model_file, output, family_file;
  std::string family_format = "c3d";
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

// --model's file, with the term flags laid over it.
NoiseModel BuildModel(const SimulateArgs& a) {
  NoiseModel m;
  if (!a.model_file.empty()) {
    std::ifstream in(a.model_file);
    if (!in) throw UsageError("cannot open --model " + a.model_file);
    nlohmann::json j;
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
  return m;
}

// ".csv" or ".c3d" (lower case) of -o; throws UsageError for anything else.
std::string OutputExtension(const std::string& output) {
  std::string ext = output.size() > 4 ? output.substr(output.size() - 4) : "";
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".csv" && ext != ".c3d") throw UsageError("-o must name a .csv or .c3d file");
  return ext;
}

void WriteRecording(const Recording& rec, const SimulateArgs& a, const std::string& ext,
                    const std::string& path) {
  if (ext == ".csv") {
    WriteViconCsv(rec, path);
    return;
  }
  C3dWriteOptions wo;
  if (a.storage == "int16") {
    wo.storage = C3dStorage::kInt16;
    wo.scale = 0.01;  // Vicon's 0.01 mm resolution
    // int16 at 0.01 mm holds +-327.67 mm; simulated markers stand 160.6 mm apart in x.
    for (const MarkerTrack& m : rec.markers) {
      for (const std::vector<double>* axis : {&m.x, &m.y, &m.z}) {
        for (double v : *axis) {
          if (std::abs(v) > 327.67) {
            throw UsageError(
                "--storage int16 holds coordinates within +-327.67 mm (0.01 mm "
                "steps); simulated marker " +
                m.label + " stands at " + std::to_string(std::lround(v)) +
                " mm (markers are placed 160.6 mm apart): simulate at most 4 "
                "markers with int16, or use --storage float");
          }
        }
      }
    }
  } else if (a.storage != "float") {
    throw UsageError("--storage must be float or int16");
  }
  WriteC3d(rec, path, wo);
}

SimulationOptions CheckedOptions(const SimulateArgs& a, const NoiseModel& m) {
  SimulationOptions so;
  so.duration_s = a.duration_s;
  so.rate_hz = a.rate_hz;
  so.markers = a.markers;
  so.seed = a.seed;
  std::string error;
  if (!so.IsValid(&error)) throw UsageError(error);
  for (const auto& s : m.sinusoids) {
    if (s.f0_hz > a.rate_hz / 2) {
      throw UsageError("sinusoid f0 " + std::to_string(s.f0_hz) +
                       " Hz is above the Nyquist frequency " + std::to_string(a.rate_hz / 2) +
                       " Hz");
    }
  }
  return so;
}

// One member of --family: {"name":..., "labels":{...}, "seed":..., model fields}.
struct FamilyMember {
  std::string name;
  std::string labels;  // KEY=VALUE,... as compare takes them
  std::optional<uint64_t> seed;
  NoiseModel model;
};

std::vector<FamilyMember> ReadFamily(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw UsageError("cannot open --family " + file);
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw UsageError(file + ": " + e.what());
  }
  if (!j.is_array() || j.empty()) throw UsageError(file + ": a family is a non-empty JSON list");
  std::vector<FamilyMember> out;
  for (size_t k = 0; k < j.size(); ++k) {
    nlohmann::json m = j[k];
    const std::string where = file + " [" + std::to_string(k) + "]: ";
    if (!m.is_object()) throw UsageError(where + "a member is a JSON object");
    FamilyMember f;
    f.name = m.value("name", "member" + std::to_string(k + 1));
    if (f.name.empty() || f.name.find_first_of("/:,") != std::string::npos)
      throw UsageError(where + "a name must be non-empty without / : ,");
    for (const FamilyMember& earlier : out) {
      if (earlier.name == f.name) {
        throw UsageError(where + "the name '" + f.name +
                         "' is taken by an earlier member (one file a member)");
      }
    }
    const nlohmann::json labels = m.value("labels", nlohmann::json::object());
    if (!labels.is_object()) throw UsageError(where + "labels is a JSON object");
    for (const auto& [key, v] : labels.items()) {
      const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
      if (key.find_first_of("=,") != std::string::npos || text.find(',') != std::string::npos)
        throw UsageError(where + "labels cannot hold '=' in a key or ',' anywhere");
      f.labels += (f.labels.empty() ? "" : ",") + key + "=" + text;
    }
    if (m.contains("seed")) f.seed = m["seed"].get<uint64_t>();
    m.erase("name");
    m.erase("labels");
    m.erase("seed");
    try {
      f.model = report::ModelFromJson(m);
    } catch (const std::exception& e) {
      throw UsageError(where + e.what());
    }
    out.push_back(std::move(f));
  }
  return out;
}

// --family: DIR/NAME.c3d|csv per member, seeded --seed + its index unless it names a seed;
// prints each file as a compare member word (FILE:LABELS) on standard output.
int RunFamily(const SimulateArgs& a) {
  if (a.family_format != "c3d" && a.family_format != "csv")
    throw UsageError("--family-format must be c3d or csv");
  const std::vector<FamilyMember> family = ReadFamily(a.family_file);
  std::filesystem::create_directories(a.output);
  for (size_t k = 0; k < family.size(); ++k) {
    SimulationOptions so = CheckedOptions(a, family[k].model);
    so.seed = family[k].seed ? *family[k].seed : a.seed + k;
    const std::string path =
        (std::filesystem::path(a.output) / (family[k].name + "." + a.family_format)).string();
    WriteRecording(SimulateRecording(family[k].model, so), a, "." + a.family_format, path);
    std::cout << path << (family[k].labels.empty() ? "" : ":" + family[k].labels) << "\n";
  }
  std::cerr << "mocapnoise: wrote " << family.size() << " recordings into " << a.output << "\n";
  return kExitOk;
}

int RunSimulate(const SimulateArgs& a) {
  if (!a.family_file.empty()) {
    if (!a.model_file.empty() || a.h_m2 || a.h_m1 || a.h_0 || a.h_1 || a.h_2 || a.drift ||
        !a.gm.empty() || !a.sin.empty())
      throw UsageError("--family gives every member's coefficients: no --model or term flags");
    return RunFamily(a);
  }
  NoiseModel m = BuildModel(a);
  SimulationOptions so = CheckedOptions(a, m);
  const std::string ext = OutputExtension(a.output);
  Recording rec = SimulateRecording(m, so);
  WriteRecording(rec, a, ext, a.output);
  std::cerr << "mocapnoise: wrote " << a.output << " (" << rec.markers.size() << " markers, "
            << rec.frames << " frames at " << rec.rate_hz << " Hz)\n";
  return kExitOk;
}

}  // namespace

void AddSimulateCommand(CLI::App& app, CommandTable& commands) {
  auto sim = std::make_shared<SimulateArgs>();
  CLI::App* simulate = app.add_subcommand(
      "simulate", "Synthetic static-marker recording from noise coefficients (docs/method.md §5)");
  simulate->add_option(
      "--model", sim->model_file,
      "JSON model (fit output, or {\"h_0\":..,\"gauss_markov\":[{\"qc\":..,\"tc_s\":..}],...});\n"
      "flags below override its fields");
  simulate->add_option("--h_m2,--hm2", sim->h_m2, "Random walk h_-2 (mm^2/s)");
  simulate->add_option("--h_m1,--hm1", sim->h_m1, "Flicker h_-1 (mm^2)");
  simulate->add_option("--h0,--h_0", sim->h_0, "White h_0 (mm^2 s)");
  simulate->add_option("--h1,--h_1", sim->h_1, "Blue h_1 (mm^2 s^2)");
  simulate->add_option("--h2,--h_2", sim->h_2, "Violet h_2 (mm^2 s^3)");
  simulate->add_option("--drift", sim->drift, "Linear drift R (mm/s)");
  simulate->add_option("--gm", sim->gm,
                       "Gauss-Markov term QC,TC (q_c mm/s^0.5, T_c s); repeatable");
  simulate->add_option("--sin", sim->sin, "Sinusoid A,F0 (peak amplitude mm, Hz); repeatable");
  simulate->add_option("--duration", sim->duration_s, "Length in s")->capture_default_str();
  simulate->add_option("--rate", sim->rate_hz, "Sample rate in Hz")->capture_default_str();
  simulate->add_option("--markers", sim->markers, "Number of markers (each axis independent)")
      ->capture_default_str();
  simulate->add_option("--seed", sim->seed, "Random seed (same output on every platform)")
      ->capture_default_str();
  simulate->add_option("--storage", sim->storage, "C3D storage: float or int16 (0.01 mm)")
      ->capture_default_str();
  simulate->add_option("--family", sim->family_file,
                       "JSON list of members [{\"name\":..,\"labels\":{\"cameras\":5},"
                       "\"seed\":..,\"h_0\":..,...}]:\n"
                       "one recording per member into -o DIR, its compare word on stdout");
  simulate->add_option("--family-format", sim->family_format, "--family files: c3d or csv")
      ->capture_default_str();
  simulate
      ->add_option("-o,--output", sim->output,
                   "FILE.csv (Vicon Trajectories) or FILE.c3d; with --family, a directory")
      ->required();
  commands.Add(simulate, [sim] { return RunSimulate(*sim); });
}

}  // namespace mocapnoise::cli
