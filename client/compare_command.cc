// `mocapnoise compare`: a study of local recordings (the paper's 2..N cameras): each member
// analysed with the usual analysis options, then compared (mocapnoise/study.h).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "client.h"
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
  // Remote: a study of a server's finished jobs instead of local files.
  RemoteOptions remote;
  std::string room;
  std::vector<std::string> labels;
  std::vector<const CLI::Option*> analysis_options;  // those a remote study cannot apply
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

// A string of the study as the table shows it: control characters escaped (labels and names
// are the user's, or another lab member's through the server).
std::string Shown(const nlohmann::json& s) { return report::Escaped(s.get<std::string>()); }

// A label value as given: 5 cameras, not 5.0.
std::string ValueText(const nlohmann::json& v) {
  if (v.is_string()) return Shown(v);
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

// The best member of each channel at tau0, 1 s and 10 s.
void WriteRanking(const nlohmann::json& s, std::ostream& out) {
  if (s["ranking"].empty()) return;
  out << "\nbest member (lowest deviation):\n";
  for (const auto& r : s["ranking"]) {
    out << "  " << std::left << std::setw(16) << Shown(r["channel"]) << "tau " << std::setw(10)
        << Fixed(r["tau_s"].get<double>()) << Shown(r["best"]) << " ("
        << Fixed(r["dev"].get<double>()) << ")\n";
  }
}

void WriteStudyTable(const nlohmann::json& s, std::ostream& out) {
  out << "study of " << s["members"].size() << " members by " << Shown(s["by"]) << " ("
      << Shown(s["order"]) << ")\n";
  const double tau0 = 1 / s["members"][0]["rate_hz"].get<double>();
  for (const auto& ch : s["channels"]) {
    const std::string unit = ch["unit"];
    out << "\n" << Shown(ch["name"]) << " (" << Shown(ch["estimator"]) << ", " << unit << ")\n";
    out << "  " << std::left << std::setw(28) << "member" << std::setw(10) << "value"
        << std::setw(12) << "dev@tau0" << std::setw(12) << "dev@1s" << std::setw(12) << "dev@10s"
        << "h_0\n";
    for (size_t k = 0; k < ch["curves"].size(); ++k) {
      const auto& pts = ch["curves"][k]["points"];
      const auto& h0 = ch["coefficients"]["h_0"]["value"][k];
      out << "  " << std::setw(28) << Shown(ch["curves"][k]["member"]) << std::setw(10)
          << ValueText(s["members"][k]["value"]) << std::setw(12) << Fixed(DevNear(pts, tau0))
          << std::setw(12) << Fixed(DevNear(pts, 1)) << std::setw(12) << Fixed(DevNear(pts, 10))
          << (h0.is_null() ? "-" : Fixed(h0.get<double>())) << "\n";
    }
  }
  WriteRanking(s, out);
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
    out << "ANOMALY " << Shown(a["channel"]) << ": " << Shown(a["from"]) << " -> " << Shown(a["to"])
        << " made the deviation larger, x" << Fixed(a["ratio"].get<double>()) << " at tau "
        << Fixed(a["tau_s"].get<double>()) << " s (z " << Fixed(a["z"].get<double>()) << ", "
        << a["taus_s"].size() << " tau)\n";
  }
  for (const char* kind : {"drops", "outliers"}) {
    for (const auto& e : s[kind]) {
      out << (std::string(kind) == "drops" ? "DROP " : "OUTLIER ") << Shown(e["channel"]) << ": "
          << Shown(e["member"]) << (std::string(kind) == "drops" ? " is lower" : " is higher")
          << " than both neighbours at tau " << Fixed(e["tau_s"].get<double>()) << " s (x"
          << Fixed(e["ratio_prev"].get<double>()) << " and x"
          << Fixed(e["ratio_next"].get<double>()) << ", z " << Fixed(e["z"].get<double>()) << ")\n";
    }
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

// The study as asked (plots, JSON or the table) and its exit status: 8 with an anomaly.
int WriteStudy(const CompareArgs& a, const nlohmann::json& j) {
  if (!a.plot.empty()) WriteStudyPlots(j, a.plot);
  WriteOutput(ToFile(a.output), [&](std::ostream& out) {
    if (a.json) {
      out << j.dump(1) << "\n";
    } else {
      WriteStudyTable(j, out);
    }
  });
  const auto anomalies = j.find("anomalies");
  return anomalies == j.end() || anomalies->empty() ? kExitOk : kExitAnomaly;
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
  }
  const Study study = BuildStudy(std::move(members), so);
  const nlohmann::json j = report::StudyToJson(study, so, analyses);
  std::vector<std::string> paths;
  for (const MemberArg& m : args) paths.push_back(m.path);
  for (const std::string& note : report::StudyNotes(paths, analyses, j)) {
    std::cerr << "mocapnoise: " << note << "\n";
  }
  if (so.numeric && a.spec.taus != "octave") {
    std::cerr << "mocapnoise: note: the more-is-worse test uses the octave tau among the "
                 "analysed ones (--taus "
              << report::Escaped(a.spec.taus) << "); --taus octave tests every octave\n";
  }
  return WriteStudy(a, j);
}

// A study of the server's finished jobs: the server builds it from the stored results, so
// nothing is uploaded or analysed again.
int RunRemoteCompare(const CompareArgs& a) {
  for (const CLI::Option* o : a.analysis_options) {
    if (o->count() > 0 && o->get_name() != "--estimator" && o->get_name() != "--channels") {
      throw UsageError(o->get_name() +
                       ": the jobs were analysed when they were submitted; a study of jobs "
                       "takes only --estimator and --channels of the analysis options");
    }
  }
  pb::CompareJobsRequest req;
  req.set_room(a.room);
  for (const auto& [k, v] : ParseLabels(a.labels)) req.add_labels(k + "=" + v);
  req.set_by(a.by);
  req.set_categorical(a.categorical);
  const std::vector<std::string> estimators = report::SplitList(a.spec.estimators);
  if (estimators.size() != 1) {
    throw UsageError("--estimator: a study of jobs compares one estimator's curves, got '" +
                     report::Escaped(a.spec.estimators) + "'");
  }
  req.set_estimator(estimators.front());
  for (const std::string& c : report::SplitList(a.spec.channels)) req.add_channels(c);
  req.set_false_alarm(a.false_alarm);
  req.set_min_ratio(a.min_ratio);
  Client c(a.remote);
  pb::Study study;
  auto ctx = c.Context(a.remote.rpc_timeout_s);
  c.Check(c.stub().CompareJobs(ctx.get(), req, &study));
  for (const std::string& e : study.excluded()) {
    std::cerr << "mocapnoise: not a member: " << report::Escaped(e) << "\n";
  }
  for (const std::string& note : study.notes()) {
    std::cerr << "mocapnoise: " << note << "\n";  // escaped by the server
  }
  return WriteStudy(a, nlohmann::json::parse(study.study_json()));
}

}  // namespace

void AddCompareCommand(CLI::App& app, CommandTable& commands) {
  auto a = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "A study: recordings of one scene under several setups, compared (exit 8: a "
      "step up the label made the noise larger)");
  cmd->add_option("MEMBER", a->members,
                  "FILE:KEY=VALUE[,KEY=VALUE...], e.g. t40_5cams.c3d:cameras=5; two or more "
                  "(or, instead, --label/--room: a study of a server's finished jobs)");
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
  const size_t before_analysis = cmd->get_options().size();
  AddAnalysisOptions(cmd, a->in, a->spec);
  const auto all = cmd->get_options();
  a->analysis_options.assign(all.begin() + static_cast<std::ptrdiff_t>(before_analysis), all.end());
  cmd->add_flag("--json", a->json, "JSON (schema mocapnoise.study/1)");
  cmd->add_option("-o,--output", a->output,
                  "Write to FILE instead of standard output (replaced whole when complete)");
  cmd->add_option("--plot", a->plot,
                  "FILE.svg: every channel's family and coefficients in one SVG; DIR: one SVG "
                  "a channel (DIR/study-CHANNEL.svg)");
  auto* jobs = cmd->add_option_group(
      "Study of finished jobs",
      "Instead of FILE members: the server's SUCCEEDED jobs of one room that carry every "
      "--label, compared from their stored results (no upload, no new analysis; --estimator "
      "and --channels choose what is compared)");
  jobs->add_option("--label", a->labels,
                   "KEY=VALUE the member jobs carry (as given to submit --label); repeatable");
  jobs->add_option("--room", a->room, "The jobs' room (default: the token's room)");
  AddRemoteOptions(jobs, a->remote);
  commands.Add(cmd, [a] {
    const bool remote = !a->labels.empty() || !a->room.empty() || !a->remote.server.empty() ||
                        !a->remote.token_file.empty();
    if (remote && !a->members.empty()) {
      throw UsageError(
          "FILE members are analysed here; --label, --room and --server select a server's "
          "finished jobs instead: give one or the other");
    }
    if (remote) return RunRemoteCompare(*a);
    if (a->members.empty()) {
      throw UsageError(
          "give two or more FILE:KEY=VALUE members, or --label KEY=VALUE (with --server, "
          "--room) for a study of a server's finished jobs");
    }
    return RunCompare(*a);
  });
}

}  // namespace mocapnoise::cli
