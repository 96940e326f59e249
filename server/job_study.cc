#include "job_study.h"

#include <algorithm>
#include <map>

#include "convert.h"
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
  for (const auto& [k, v] : q.labels) s += ", " + report::Escaped(k + "=" + v);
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

JobStudy BuildJobStudy(JobStore& store, const JobStudyQuery& q) {
  JobStudy out;
  std::vector<JobRecord> members;
  std::vector<std::string> file_names;
  for (JobRecord& job : Matching(store, q)) {
    std::string file_name;
    try {
      file_name = ParseMeta(job).file_name;
    } catch (const CorruptRecord&) {
      out.excluded.push_back(JobName(job.id) + ": its stored request does not parse");
      continue;
    }
    if (job.state != JobState::kSucceeded) {
      std::string why = job.error_message.empty() ? "" : " (" + job.error_message + ")";
      out.excluded.push_back(Described(job, file_name) + ": " + JobStateName(job.state) + why);
    } else if (!job.labels.count(q.options.by)) {
      out.excluded.push_back(Described(job, file_name) + ": no label " + q.options.by);
    } else {
      members.push_back(std::move(job));
      file_names.push_back(std::move(file_name));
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
  std::map<std::string, int> uses;
  for (const std::string& n : file_names) ++uses[n];
  std::vector<nlohmann::json> analyses;
  std::vector<StudyMember> study_members;
  for (size_t k = 0; k < members.size(); ++k) {
    const JobRecord& job = members[k];
    std::optional<std::string> result = store.GetResult(job.id);
    if (!result) throw StoreError("the stored result of " + JobName(job.id) + " is missing");
    analyses.push_back(nlohmann::json::parse(*result));
    std::string name = file_names[k].empty() || uses[file_names[k]] > 1
                           ? Described(job, file_names[k])
                           : file_names[k];
    study_members.push_back(report::StudyMemberFromJson(std::move(name), job.labels,
                                                        analyses.back(), q.options.estimator));
  }
  const Study study = BuildStudy(std::move(study_members), q.options);
  for (size_t input : study.order) out.job_ids.push_back(members[input].id);
  out.study = report::StudyToJson(study, q.options, analyses);
  return out;
}

}  // namespace mocapnoise::server
