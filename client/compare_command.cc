// `mocapnoise compare`: a study of local recordings (the paper's 2..N cameras): each member
// analysed with the usual analysis options, then compared (mocapnoise/study.h).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "exit_codes.h"
#include "local_commands.h"
#include "local_input.h"
#include "mocapnoise/analysis.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/result_json.h"
#include "mocapnoise/report/spec_args.h"
#include "mocapnoise/report/study_json.h"
#include "mocapnoise/study.h"
#include "output_args.h"
#include "plot/plot_study.h"
#include "request_args.h"

namespace mocapnoise::cli {

namespace {

struct CompareArgs {
  std::vector<std::string> members;  // FILE:KEY=VALUE[,KEY=VALUE...]
  CommonInput in;
  report::SpecArgs spec;
  std::string by;
  bool categorical = false;
  double false_alarm = 0.01, min_ratio = 1.1;
  bool json = false;
  std::string output, plot;
};

OutputArgs ToFile(const std::string& path) {
  OutputArgs o;
  o.output = path;
  return o;
}

struct MemberArg {
  std::string path;
  std::map<std::string, std::string> labels;
};

// FILE:KEY=VALUE[,KEY=VALUE...]: the labels follow the last ':' (a path may hold ':' itself).
MemberArg ParseMember(const std::string& word) {
  const auto colon = word.rfind(':');
  if (colon == std::string::npos || colon == 0 || word.find('=', colon) == std::string::npos) {
    throw UsageError("a member is FILE:KEY=VALUE[,KEY=VALUE...] (got '" + word + "')");
  }
  // Every item, empty ones too (SplitList drops them; an empty label is an error here).
  std::vector<std::string> items;
  std::stringstream labels(word.substr(colon + 1) + ",");
  for (std::string item; std::getline(labels, item, ',');) items.push_back(item);
  return {word.substr(0, colon), ParseLabels(items, "member '" + word + "'")};
}

std::string Fixed(double v, int digits = 3) {
  std::ostringstream s;
  s << std::setprecision(digits) << v;
  return s.str();
}

// A label value as given: 5 cameras, not 5.0.
std::string ValueText(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  return Fixed(v.get<double>(), 6);
}

// The member's deviation at the octave point nearest tau (log distance), or NaN.
double DevNear(const nlohmann::json& points, double tau) {
  double best = NAN, dist = HUGE_VAL;
  for (const auto& p : points) {
    const double d = std::abs(std::log(p["tau_s"].get<double>() / tau));
    if (d < dist) {
      dist = d;
      best = p["dev"].get<double>();
    }
  }
  return dist < std::log(2.0) ? best : NAN;
}

// What a reader of the study should know about its members: their own warnings (a truncated
// file, a channel Hampel rewrote), members of different lengths, and channels that do not
// move at all, whose steps the test cannot judge.
void ReportMembers(const std::vector<MemberArg>& args, const std::vector<nlohmann::json>& analyses,
                   const nlohmann::json& study) {
  double shortest_s = HUGE_VAL, longest_s = 0;
  for (size_t k = 0; k < args.size(); ++k) {
    for (const auto& w : analyses[k].value("warnings", nlohmann::json::array())) {
      std::cerr << "mocapnoise: " << report::Escaped(args[k].path)
                << ": warning: " << report::Escaped(w.get<std::string>()) << "\n";
    }
    const auto& in = analyses[k]["input"];
    const double length_s = in.value("frames", 0.0) / in.value("rate_hz", 1.0);
    shortest_s = std::min(shortest_s, length_s);
    longest_s = std::max(longest_s, length_s);
  }
  if (longest_s > 1.5 * shortest_s) {
    std::cerr << "mocapnoise: note: the members are " << Fixed(shortest_s) << " to "
              << Fixed(longest_s)
              << " s long; a step is tested only at the tau both of its members reach\n";
  }
  for (const auto& ch : study["channels"]) {
    for (const auto& c : ch["curves"]) {
      bool moves = false;
      for (const auto& p : c["points"]) moves = moves || p.value("dev", 0.0) > 0;
      if (!moves) {
        std::cerr << "mocapnoise: warning: " << report::Escaped(c["member"].get<std::string>())
                  << ": channel " << report::Escaped(ch["name"].get<std::string>())
                  << " has no non-zero deviation (a frozen or empty channel?); the steps to "
                     "and from it are not tested\n";
      }
    }
  }
}

void WriteStudyTable(const nlohmann::json& s, std::ostream& out) {
  out << "study of " << s["members"].size() << " members by " << s["by"].get<std::string>() << " ("
      << s["order"].get<std::string>() << ")\n";
  const double tau0 = 1 / s["members"][0]["rate_hz"].get<double>();
  for (const auto& ch : s["channels"]) {
    const std::string unit = ch["unit"];
    out << "\n"
        << ch["name"].get<std::string>() << " (" << ch["estimator"].get<std::string>() << ", "
        << unit << ")\n";
    out << "  " << std::left << std::setw(28) << "member" << std::setw(10) << "value"
        << std::setw(12) << "dev@tau0" << std::setw(12) << "dev@1s" << std::setw(12) << "dev@10s"
        << "h_0\n";
    for (size_t k = 0; k < ch["curves"].size(); ++k) {
      const auto& pts = ch["curves"][k]["points"];
      const auto& h0 = ch["coefficients"]["h_0"]["value"][k];
      out << "  " << std::setw(28) << ch["curves"][k]["member"].get<std::string>() << std::setw(10)
          << ValueText(s["members"][k]["value"]) << std::setw(12) << Fixed(DevNear(pts, tau0))
          << std::setw(12) << Fixed(DevNear(pts, 1)) << std::setw(12) << Fixed(DevNear(pts, 10))
          << (h0.is_null() ? "-" : Fixed(h0.get<double>())) << "\n";
    }
  }
  if (s["order"] == "categorical") {
    out << "\nno more-is-worse test (--categorical orders by the label's text)\n";
    return;
  }
  const auto& t = s["test"];
  out << "\nmore-is-worse test: " << t["tests"].get<int64_t>() << " comparisons, ratio > "
      << t["min_ratio"].get<double>() << ", family-wise false alarm "
      << t["false_alarm"].get<double>() << " (z > " << Fixed(t["z_critical"].get<double>())
      << ")\n";
  if (s["anomalies"].empty()) out << "no anomaly\n";
  for (const auto& a : s["anomalies"]) {
    out << "ANOMALY " << a["channel"].get<std::string>() << ": " << a["from"].get<std::string>()
        << " -> " << a["to"].get<std::string>() << " made the deviation larger, x"
        << Fixed(a["ratio"].get<double>()) << " at tau " << Fixed(a["tau_s"].get<double>())
        << " s (z " << Fixed(a["z"].get<double>()) << ", " << a["taus_s"].size() << " tau)\n";
  }
}

void WriteStudyPlots(const nlohmann::json& study, const std::string& where) {
  const bool one_file = where.size() > 4 && where.substr(where.size() - 4) == ".svg";
  if (one_file) {
    WriteOutput(ToFile(where), [&](std::ostream& svg) { svg << plot::StudySvg(study, {}); });
    std::cerr << "mocapnoise: wrote " << where << "\n";
    return;
  }
  std::filesystem::create_directories(where);
  for (const auto& ch : study["channels"]) {
    const std::string name = ch["name"];
    const std::string file = (std::filesystem::path(where) / plot::StudyFileName(name)).string();
    WriteOutput(ToFile(file), [&](std::ostream& svg) { svg << plot::StudySvg(study, {name}); });
  }
  std::cerr << "mocapnoise: wrote " << study["channels"].size() << " plot(s) into " << where
            << "\n";
}

int RunCompare(const CompareArgs& a) {
  AnalysisSpec spec = report::BuildSpec(a.spec);
  StudyOptions so;
  so.by = a.by;
  so.numeric = !a.categorical;
  so.estimator = spec.estimators.front();
  so.false_alarm = a.false_alarm;
  so.min_ratio = a.min_ratio;
  std::string error;
  if (!so.IsValid(&error)) throw UsageError(error);
  std::vector<MemberArg> args;
  for (const std::string& w : a.members) args.push_back(ParseMember(w));
  std::vector<nlohmann::json> analyses;
  std::vector<StudyMember> members;
  for (const MemberArg& m : args) {
    ReadOptions read_options = a.in.Options();
    report::ApplyReadArgs(a.spec, read_options);
    Recording rec = ReadRecording(m.path, read_options);
    ProgressSink sink;
    AnalysisResult result = Analyze(std::move(rec), spec, sink);
    analyses.push_back(report::AnalysisToJson(result));
    members.push_back(
        report::StudyMemberFromJson(FileName(m.path), m.labels, analyses.back(), so.estimator));
    if (analyses.back()["static_check"].value("verdict", "") == "not_static") {
      std::cerr << "mocapnoise: " << m.path << " is not static (motion, not noise)\n";
    }
  }
  const Study study = BuildStudy(std::move(members), so);
  const nlohmann::json j = report::StudyToJson(study, so, analyses);
  ReportMembers(args, analyses, j);
  if (so.numeric && a.spec.taus != "octave") {
    std::cerr << "mocapnoise: note: the more-is-worse test uses the octave tau among the "
                 "analysed ones (--taus "
              << report::Escaped(a.spec.taus) << "); --taus octave tests every octave\n";
  }
  if (!a.plot.empty()) WriteStudyPlots(j, a.plot);
  WriteOutput(ToFile(a.output), [&](std::ostream& out) {
    if (a.json) {
      out << j.dump(1) << "\n";
    } else {
      WriteStudyTable(j, out);
    }
  });
  return study.anomalies.empty() ? kExitOk : kExitAnomaly;
}

}  // namespace

void AddCompareCommand(CLI::App& app, CommandTable& commands) {
  auto a = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "A study: recordings of one scene under several setups, compared (exit 8: a "
      "step up the label made the noise larger)");
  cmd->add_option("MEMBER", a->members,
                  "FILE:KEY=VALUE[,KEY=VALUE...], e.g. t40_5cams.c3d:cameras=5; two or more")
      ->required();
  cmd->add_option("--by", a->by, "The label that orders the members (numeric unless --categorical)")
      ->required();
  cmd->add_flag("--categorical", a->categorical,
                "Order by the label's text; no more-is-worse test");
  cmd->add_option("--false-alarm", a->false_alarm,
                  "Family-wise false-alarm probability of the more-is-worse test (Sidak over "
                  "every step, channel and octave tau)")
      ->capture_default_str();
  cmd->add_option("--min-ratio", a->min_ratio,
                  "Smallest ADEV ratio (next member / this one) reported as more-is-worse")
      ->capture_default_str();
  AddAnalysisOptions(cmd, a->in, a->spec);
  cmd->add_flag("--json", a->json, "JSON (schema mocapnoise.study/1)");
  cmd->add_option("-o,--output", a->output,
                  "Write to FILE instead of standard output (replaced whole when complete)");
  cmd->add_option("--plot", a->plot,
                  "FILE.svg: every channel's family and coefficients in one SVG; DIR: one SVG "
                  "a channel (DIR/study-CHANNEL.svg)");
  commands.Add(cmd, [a] { return RunCompare(*a); });
}

}  // namespace mocapnoise::cli
