#include "job_study.h"

#include <algorithm>
#include <map>

#include "convert.h"
#include "mocapnoise/api/spec.h"
#include "mocapnoise/error.h"
#include "mocapnoise/report/escape.h"
#include "mocapnoise/report/study_json.h"

namespace mocapnoise::server {

namespace {

bool CarriesAll(const JobRecord& job, const JobStudyQuery& q) {
  return std::all_of(q.labels.begin(), q.labels.end(), [&](const auto& kv) {
    auto it = job.labels.find(kv.first);
    return it != job.labels.end() && it->second == kv.second;
  });
}

std::string Selection(const JobStudyQuery& q) {
  std::string s = "room " + q.room;
  for (const auto& [k, v] : q.labels) s += ", " + k + "=" + v;
  return s;
}

// The room's jobs with every label, oldest first.
std::vector<JobRecord> Matching(JobStore& store, const JobStudyQuery& q) {
  JobFilter f;
  f.room = q.room;
  if (!q.labels.empty()) std::tie(f.label_key, f.label_value) = q.labels.front();
  std::vector<JobRecord> out;
  constexpr int kPage = 500;
  for (int64_t before = 0;;) {
    std::vector<JobRecord> page = store.ListJobs(f, before, kPage);
    for (JobRecord& j : page) {
      if (CarriesAll(j, q)) out.push_back(std::move(j));
    }
    if (static_cast<int>(page.size()) < kPage) break;
    before = page.back().id;
    // Excluded jobs count too: a selection this wide is not one study.
    if (static_cast<int>(out.size()) > 4 * kMaxStudyMembers) break;
  }
  std::reverse(out.begin(), out.end());
  return out;
}

std::string Described(const JobRecord& job, const std::string& file_name) {
  return JobName(job.id) + (file_name.empty() ? "" : " (" + file_name + ")");
}

}  // namespace

std::vector<std::pair<std::string, std::string>> CurveWords(const pb::AnalysisSpec& spec) {
  const report::SpecArgs a = api::SpecArgsFromProto(spec);
  auto number = [](std::optional<double> v) { return v ? std::to_string(*v) : "(not given)"; };
  return {{"--taus", a.taus},
          {"--data-type", a.data_type},
          {"--hampel", a.hampel},
          {"--confidence", std::to_string(a.confidence)},
          {"--totdev-bias-correction", a.totdev_bias_correction ? "on" : "off"},
          {"--edf", a.edf},
          {"--alpha", a.alpha ? std::to_string(*a.alpha) : "(identified)"},
          {"--unit", a.unit.empty() ? "(from the file)" : a.unit},
          {"--rate", number(spec.has_rate_hz() ? std::optional(spec.rate_hz()) : std::nullopt)},
          {"--resample", number(a.resample_hz)},
          {"--max-gap", std::to_string(a.max_gap_s)}};
}

JobStudy BuildJobStudy(JobStore& store, const JobStudyQuery& q) {
  JobStudy out;
  std::vector<JobRecord> members;
  std::vector<std::string> file_names;
  std::vector<std::vector<std::pair<std::string, std::string>>> curve_words;
  for (JobRecord& job : Matching(store, q)) {
    JobMeta meta;
    try {
      meta = ParseMeta(job);
    } catch (const CorruptRecord&) {
      out.excluded.push_back(JobName(job.id) + ": its stored request does not parse");
      continue;
    }
    std::string& file_name = meta.file_name;
    if (job.state != JobState::kSucceeded) {
      std::string why = job.error_message.empty() ? "" : " (" + job.error_message + ")";
      out.excluded.push_back(Described(job, file_name) + ": " + JobStateName(job.state) + why);
    } else if (!job.labels.count(q.options.by)) {
      out.excluded.push_back(Described(job, file_name) + ": no label " + q.options.by);
    } else {
      members.push_back(std::move(job));
      file_names.push_back(std::move(file_name));
      curve_words.push_back(CurveWords(meta.spec));
    }
  }
  if (members.size() > static_cast<size_t>(kMaxStudyMembers)) {
    throw SpecError(std::to_string(members.size()) + " jobs of " + Selection(q) +
                    " would be members; a study has at most " + std::to_string(kMaxStudyMembers) +
                    " (narrow the labels)");
  }
  if (members.size() < 2) {
    std::string seen = out.excluded.empty() ? "" : "; not members: " + out.excluded.front();
    if (out.excluded.size() > 1)
      seen += " and " + std::to_string(out.excluded.size() - 1) + " more";
    throw SpecError("a study needs two or more SUCCEEDED jobs with label " + q.options.by +
                    " among the jobs of " + Selection(q) + ", found " +
                    std::to_string(members.size()) + seen);
  }
  // Members analysed differently would differ by how they were analysed, not by their setup.
  const auto& words0 = curve_words.front();
  for (size_t k = 1; k < members.size(); ++k) {
    const auto& words = curve_words[k];
    for (size_t w = 0; w < words.size(); ++w) {
      if (words[w] == words0[w]) continue;
      throw SpecError(Described(members[k], file_names[k]) + " was analysed with " +
                      words[w].first + " " + words[w].second + " but " +
                      Described(members.front(), file_names.front()) + " with " + words0[w].first +
                      " " + words0[w].second +
                      ": a study compares curves computed alike (narrow the labels, or "
                      "resubmit with the same analysis options)");
    }
  }
  std::map<std::string, int> uses;
  for (const std::string& n : file_names) ++uses[n];
  std::vector<nlohmann::json> analyses;
  std::vector<StudyMember> study_members;
  std::vector<std::string> names;
  for (size_t k = 0; k < members.size(); ++k) {
    const JobRecord& job = members[k];
    std::optional<std::string> result = store.GetResult(job.id);
    if (!result) throw StoreError("the stored result of " + JobName(job.id) + " is missing");
    analyses.push_back(nlohmann::json::parse(*result));
    std::string name = file_names[k].empty()     ? JobName(job.id)
                       : uses[file_names[k]] > 1 ? file_names[k] + " (" + JobName(job.id) + ")"
                                                 : file_names[k];
    names.push_back(name);
    study_members.push_back(report::StudyMemberFromJson(std::move(name), job.labels,
                                                        analyses.back(), q.options.estimator));
  }
  const Study study = BuildStudy(std::move(study_members), q.options);
  for (size_t input : study.order) out.job_ids.push_back(members[input].id);
  out.study = report::StudyToJson(study, q.options, analyses);
  out.notes = report::StudyNotes(names, analyses, out.study);
  return out;
}

}  // namespace mocapnoise::server
