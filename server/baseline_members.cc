#include "baseline_members.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "job_study.h"
#include "mocapnoise/api/digest.h"
#include "mocapnoise/error.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/report/escape.h"
#include "room_baseline.h"

namespace mocapnoise::server {

namespace {

bool CarriesAll(const JobRecord& job, const BaselineQuery& q) {
  return std::all_of(q.labels.begin(), q.labels.end(), [&](const auto& kv) {
    auto it = job.labels.find(kv.first);
    return it != job.labels.end() && it->second == kv.second;
  });
}

std::string WordName(const std::string& word) { return word.substr(0, word.find(' ')); }

// A job that may be a member: SUCCEEDED, static, with the baseline's curve.
struct Examined {
  JobRecord job;
  nlohmann::json analysis;
  std::vector<std::string> words;
  std::string digest;       // its recording ("" when unknown: a recording of its own)
  bool rate_given = false;  // --rate was given (else its rate is the file's)
};

struct LeftOut {
  int64_t id = 0;
  std::string what;      // "jobs/7 (FAILED: ...)"
  std::string category;  // "FAILED", "alerted", "not static", ...: for the summary
};

LeftOut Left(int64_t id, const std::string& why, std::string category) {
  return LeftOut{id, JobName(id) + " (" + why + ")", std::move(category)};
}

// One job of the selection: a candidate member, or why it is none.
std::optional<LeftOut> Examine(JobStore& store, const JobRecord& job, const BaselineQuery& q,
                               Examined* out) {
  if (job.state != JobState::kSucceeded) {
    const std::string state = JobStateName(job.state);
    // QUEUED, RUNNING, RECEIVING: not analysed yet; a member once it has succeeded and the
    // baseline is made again.
    const std::string why = !IsFinal(job.state) ? "not analysed yet: create the baseline again "
                                                  "once it has SUCCEEDED"
                                                : job.error_message;
    return Left(job.id, state + (why.empty() ? "" : ": " + why), state);
  }
  if (job.check && job.check->verdict == "alert") {
    return Left(job.id, "its check was alert: a faulty session is no reference", "alerted");
  }
  // A warned session is suspect too: --last N passes over it; a --label selection names its
  // sessions, so a labelled one stays a member.
  if (job.check && job.check->verdict == "warn" && q.labels.empty()) {
    return Left(job.id,
                "its check was warn: a suspect session is no reference for --last (label it "
                "and select with --label to keep it)",
                "warned");
  }
  JobMeta meta;
  std::optional<std::string> result;
  try {
    meta = ParseMeta(job);
    result = store.GetResult(job.id);
    if (!result) return Left(job.id, "its stored result is missing", "unreadable");
    out->analysis = nlohmann::json::parse(*result);
  } catch (const CorruptRecord&) {
    return Left(job.id, "its stored request does not parse", "unreadable");
  } catch (const nlohmann::json::exception&) {
    return Left(job.id, "its stored result does not parse", "unreadable");
  }
  // --last N counts reference sessions: a truncated export is none. With labels alone the
  // member length rule (OfOneLength) says why a truncated one is out.
  if (q.last_n > 0) {
    if (const std::string why = TruncationWarning(out->analysis); !why.empty()) {
      return Left(job.id, "the recording is truncated: " + why, "truncated");
    }
  }
  if (const std::string why = NotStatic(out->analysis); !why.empty()) {
    return Left(job.id, why, "not static");
  }
  const std::string estimator(EstimatorName(q.estimator));
  if (!HasCurve(out->analysis, estimator)) {
    const std::string asked = meta.spec.estimators().empty() ? "oadev" : meta.spec.estimators();
    return Left(job.id, "no " + estimator + " curve: analysed with --estimator " + asked,
                "without a " + estimator + " curve");
  }
  out->job = job;
  out->words = FingerprintWords(EffectiveWords(SpecWords(meta.spec), out->analysis), q.estimator);
  out->digest = RecordingDigest(job, meta);
  out->rate_given = meta.spec.has_rate_hz();
  return std::nullopt;
}

// "6 jobs with fail=1, all FAILED" or "of the 9 jobs with fail=1, 5 are left out: 3 FAILED, 2
// not static (jobs/3: FAILED (...), ...)".
std::string Summary(const BaselineQuery& q, size_t matched, const std::vector<LeftOut>& left) {
  if (left.empty()) return "";
  std::map<std::string, int> by;
  for (const LeftOut& l : left) ++by[l.category];
  const std::string jobs =
      std::to_string(matched) + " job" + (matched == 1 ? "" : "s") + " with " + Selection(q);
  if (by.size() == 1 && left.size() == matched) {
    return jobs + ", all " + by.begin()->first + " (" + left.front().what +
           (left.size() > 1 ? ", ..." : "") + ")";
  }
  std::string counts;
  for (const auto& [category, n] : by) {
    counts += (counts.empty() ? "" : ", ") + std::to_string(n) + " " + category;
  }
  return "of the " + jobs + ", " + std::to_string(left.size()) +
         (left.size() == 1 ? " is" : " are") + " left out: " + counts + " (" + left.front().what +
         (left.size() > 1 ? ", ..." : "") + ")";
}

}  // namespace

bool HasCurve(const nlohmann::json& analysis, const std::string& estimator) {
  const nlohmann::json channels = analysis.value("channels", nlohmann::json::array());
  return std::any_of(channels.begin(), channels.end(), [&](const nlohmann::json& c) {
    return c.is_object() && c.value("curves", nlohmann::json::object()).contains(estimator);
  });
}

std::vector<std::string> SpecWords(const pb::AnalysisSpec& spec) {
  std::vector<std::string> words;
  for (const auto& [word, value] : CurveWords(spec)) words.push_back(word + " " + value);
  return words;
}

std::vector<std::string> EffectiveWords(const std::vector<std::string>& words,
                                        const nlohmann::json& analysis) {
  const nlohmann::json input = analysis.value("input", nlohmann::json::object());
  std::string unit;
  double rate_hz = 0;
  if (input.is_object()) {
    if (input.contains("unit") && input["unit"].is_string()) unit = input["unit"];
    if (input.contains("rate_hz") && input["rate_hz"].is_number()) rate_hz = input["rate_hz"];
  }
  auto value_of = [&](const std::string& name) {
    for (const std::string& w : words) {
      if (WordName(w) == name) return w.substr(std::min(w.size(), name.size() + 1));
    }
    return std::string();
  };
  const bool resampled = value_of("--resample") != "(not given)";
  std::optional<double> alpha;
  try {
    if (const std::string a = value_of("--alpha"); !a.empty() && a != "(identified)")
      alpha = std::stod(a);
  } catch (const std::exception&) {  // an unreadable word is compared as it is
  }
  std::vector<std::string> out;
  for (const std::string& w : words) {
    const std::string name = WordName(w);
    if (name == "--unit" && !unit.empty()) {
      out.push_back("--unit " + unit);
    } else if (name == "--rate" && rate_hz > 0) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "--rate %g", rate_hz);
      out.push_back(buf);
    } else if (name == "--max-gap" && !resampled) {
      continue;
    } else if (name == "--totdev-bias-correction" && alpha && *alpha > -1) {
      out.push_back("--totdev-bias-correction off");
    } else if (name == "--alpha" && alpha && *alpha < -1) {
      out.push_back("--alpha -2 or below");  // 0.750 for every alpha < -1
    } else {
      out.push_back(w);
    }
  }
  return out;
}

std::vector<std::string> FingerprintWords(const std::vector<std::string>& words,
                                          Estimator estimator) {
  const bool totdev = estimator == Estimator::kTotdev;
  const bool corrected =
      std::find(words.begin(), words.end(), "--totdev-bias-correction on") != words.end();
  std::vector<std::string> out;
  for (const std::string& w : words) {
    const std::string name = WordName(w);
    if (name == "--confidence") continue;
    if (name == "--totdev-bias-correction" && !totdev) continue;
    if (name == "--alpha" && !(totdev && corrected)) continue;
    out.push_back(w);
  }
  return out;
}

std::vector<std::string> FingerprintWords(const pb::AnalysisSpec& spec, Estimator estimator) {
  return FingerprintWords(SpecWords(spec), estimator);
}

std::string DifferingWord(const std::vector<std::string>& words,
                          const std::vector<std::string>& base_words, const std::string& base_has) {
  auto value_of = [](const std::vector<std::string>& ws, const std::string& name) {
    for (const std::string& w : ws) {
      if (WordName(w) == name) return w;
    }
    return name + " (not given)";
  };
  for (const std::vector<std::string>* side : {&words, &base_words}) {
    for (const std::string& w : *side) {
      const std::string name = WordName(w);
      const std::string mine = value_of(words, name), theirs = value_of(base_words, name);
      if (mine != theirs) {
        return mine + " where " + base_has + " " + theirs;
      }
    }
  }
  return "";
}

std::string AnalysedDifferently(const std::vector<std::string>& words,
                                const std::vector<std::string>& base_words,
                                const std::string& base_has, const std::string& base,
                                bool rate_given) {
  auto value_of = [](const std::vector<std::string>& ws, const std::string& name) {
    for (const std::string& w : ws) {
      if (WordName(w) == name) return w.substr(std::min(w.size(), name.size() + 1));
    }
    return std::string("(not given)");
  };
  const auto is_number = [](const std::string& v) {
    return !v.empty() && std::isdigit(static_cast<unsigned char>(v.front()));
  };
  const std::string mine_hz = value_of(words, "--rate"), base_hz = value_of(base_words, "--rate");
  // A rate read from the file is no flag of this job: say how it was recorded.
  if (!rate_given && mine_hz != base_hz && is_number(mine_hz) && is_number(base_hz)) {
    return "recorded at " + mine_hz + " Hz; " + base + " are " + base_hz +
           " Hz (a check compares sessions of one rate)";
  }
  const std::string differs = DifferingWord(words, base_words, base_has);
  if (differs.empty()) return "";
  // "--unit (from the file)" stays where the file named no unit (a series file: its values are
  // taken as they are, in no unit the server can compare with a named one).
  constexpr const char* kNoUnit = "(from the file)";
  const std::string mine_unit = value_of(words, "--unit"),
                    base_unit = value_of(base_words, "--unit");
  if (differs.starts_with("--unit ") && (mine_unit == kNoUnit) != (base_unit == kNoUnit)) {
    return mine_unit == kNoUnit
               ? "this job's file names no unit (and no --unit was given); " + base + " are in " +
                     base_unit + " (give --unit " + base_unit + ")"
               : base +
                     " name no unit (their files give none and no --unit was given); this "
                     "job is in " +
                     mine_unit + " (--unit or its file): analyse both alike";
  }
  return "analysed with " + differs;
}

std::string NotStatic(const nlohmann::json& analysis) {
  const nlohmann::json s = analysis.value("static_check", nlohmann::json::object());
  if (!s.is_object() || s.value("verdict", "") != "not_static") return "";
  return "the recording is not static: " + s.value("reason", std::string("the markers moved"));
}

std::string Selection(const BaselineQuery& q) {
  std::string s;
  for (const auto& [k, v] : q.labels) s += (s.empty() ? "" : ", ") + k + "=" + v;
  if (s.empty()) s = "room " + q.room;
  if (q.last_n > 0) s += ", the last " + std::to_string(q.last_n);
  return s;
}

BaselineMembers ChooseMembers(JobStore& store, const BaselineQuery& q) {
  JobFilter f;
  f.room = q.room;
  if (!q.labels.empty()) std::tie(f.label_key, f.label_value) = q.labels.front();
  std::vector<Examined> candidates;  // newest first
  std::vector<LeftOut> left;
  size_t matched = 0;
  // With --last: the newest N recordings analysed alike, so the walk ends when N candidates
  // of other recordings share words.
  std::map<std::vector<std::string>, int> uses;
  std::set<std::pair<std::vector<std::string>, std::string>> seen;  // words, recording
  const std::vector<std::string>* reached = nullptr;
  auto done = [&] { return reached != nullptr; };
  constexpr int kPage = 500;
  for (int64_t before = 0; !done();) {
    std::vector<JobRecord> page = store.ListJobs(f, before, kPage);
    for (const JobRecord& j : page) {
      if (!CarriesAll(j, q)) continue;
      ++matched;
      Examined c;
      if (std::optional<LeftOut> l = Examine(store, j, q, &c)) {
        left.push_back(std::move(*l));
      } else {
        const auto use = uses.try_emplace(c.words, 0).first;
        if ((c.digest.empty() || seen.emplace(c.words, c.digest).second) &&
            ++use->second == q.last_n) {
          reached = &use->first;
        }
        candidates.push_back(std::move(c));
      }
      if (done()) break;
    }
    if (static_cast<int>(page.size()) < kPage) break;
    if (static_cast<int>(candidates.size()) > kMaxBaselineMembers) break;
    before = page.back().id;
  }
  if (static_cast<int>(candidates.size()) > kMaxBaselineMembers) {
    throw SpecError("more than " + std::to_string(kMaxBaselineMembers) + " jobs of room " + q.room +
                    " match " + Selection(q) +
                    "; a baseline has at most that many (narrow the labels or give --last)");
  }
  // Else the words most candidates share (ties: the newest's).
  std::vector<std::string> words;
  if (reached) {
    words = *reached;
  } else if (!candidates.empty()) {
    int most = 0;
    for (const auto& [w, n] : uses) most = std::max(most, n);
    for (const Examined& c : candidates) {
      if (uses[c.words] == most) {
        words = c.words;
        break;
      }
    }
  }
  BaselineMembers out;
  out.words = words;
  out.stopped_at_last = reached != nullptr;
  // One recording is one session: of the jobs of one recording the newest is the member.
  std::map<std::string, int64_t> newest;  // recording -> its member
  for (Examined& c : candidates) {        // newest first
    if (c.words != words) {
      left.push_back(
          Left(c.job.id,
               AnalysedDifferently(c.words, words, "the members have", "the members", c.rate_given),
               "analysed with other options"));
      continue;
    }
    if (!c.digest.empty()) {
      const auto [it, first] = newest.emplace(c.digest, c.job.id);
      if (!first) {
        left.push_back(Left(c.job.id,
                            "the same recording as " + JobName(it->second) +
                                ", whose analysis is kept: a recording is one session",
                            "repeats of a member's recording"));
        continue;
      }
    }
    out.ids.push_back(c.job.id);
    out.analyses.push_back(std::move(c.analysis));
    out.digests.push_back(c.digest);
  }
  std::reverse(out.ids.begin(), out.ids.end());  // oldest first
  std::reverse(out.analyses.begin(), out.analyses.end());
  std::reverse(out.digests.begin(), out.digests.end());
  std::sort(left.begin(), left.end(),
            [](const LeftOut& a, const LeftOut& b) { return a.id > b.id; });  // newest first
  for (const LeftOut& l : left) out.left_out.push_back(l.what);
  const int min_members = CheckOptions{}.min_members;
  if (static_cast<int>(out.ids.size()) < min_members) {
    const std::string summary = Summary(q, matched, left);
    throw SpecError("a baseline needs " + std::to_string(min_members) +
                    " or more SUCCEEDED static jobs of room " + q.room + " analysed alike, found " +
                    std::to_string(out.ids.size()) + " (" + Selection(q) + ")" +
                    (summary.empty() ? "" : ": " + summary));
  }
  return out;
}

std::string RecordingDigest(const JobRecord& job, const JobMeta& meta) {
  if (!meta.recording_sha256.empty()) return meta.recording_sha256;
  if (job.recording_path.empty()) return "";
  try {
    uint64_t size = 0;
    return api::FileSha256Hex(job.recording_path, &size);
  } catch (const std::exception&) {
    return "";  // no file to tell: the job counts as its own recording
  }
}

std::string TruncationWarning(const nlohmann::json& analysis) {
  for (const nlohmann::json& w : analysis.value("warnings", nlohmann::json::array())) {
    // core/io/c3d_reader.cc: "file holds N complete frames but declares M; reading N".
    if (w.is_string() &&
        w.get<std::string>().find("complete frames but declares") != std::string::npos) {
      return w.get<std::string>();
    }
  }
  return "";
}

double RecordingLengthS(const nlohmann::json& analysis) {
  const nlohmann::json input = analysis.value("input", nlohmann::json::object());
  if (!input.is_object()) return 0;
  const double rate_hz = input.value("rate_hz", 0.0);
  const double frames = input.value("frames", 0.0);
  return rate_hz > 0 ? frames / rate_hz : 0;
}

namespace {

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.1f s" : "%.0f s", s);
  return buf;
}

}  // namespace

std::vector<Candidate> OfOneLength(std::vector<Candidate> candidates,
                                   std::vector<std::string>* left_out) {
  std::vector<double> lengths;
  for (const Candidate& c : candidates) lengths.push_back(c.length_s);
  if (lengths.empty()) return candidates;
  std::sort(lengths.begin(), lengths.end());
  const size_t n = lengths.size();
  const double median = n % 2 ? lengths[n / 2] : 0.5 * (lengths[n / 2 - 1] + lengths[n / 2]);
  std::vector<Candidate> out;
  for (Candidate& c : candidates) {
    if (median > 0 &&
        (c.length_s * kMemberLengthFactor < median || c.length_s > kMemberLengthFactor * median)) {
      left_out->push_back(JobName(c.job_id) + " (" + Seconds(c.length_s) +
                          " long, the members' median is " + Seconds(median) +
                          ": a member is 0.5x to 2x the median length)");
      continue;
    }
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<Candidate> OfMostChannels(std::vector<Candidate> candidates,
                                      std::vector<std::string>* left_out, size_t* majority) {
  std::vector<std::set<std::string>> channels;
  std::map<size_t, int> by_count;  // channels a member has -> members with that many
  for (const Candidate& c : candidates) {
    std::set<std::string> mine;
    for (const ChannelValue& v : c.values) mine.insert(v.channel);
    ++by_count[mine.size()];
    channels.push_back(std::move(mine));
  }
  if (*majority == 0) {  // the majority's channel count (ties: the larger)
    int members = 0;
    for (const auto& [n, k] : by_count) {
      if (k >= members) *majority = n, members = k;
    }
  }
  const size_t most = *majority;
  std::set<std::string> theirs;  // the channels of the members with that many
  for (const std::set<std::string>& c : channels) {
    if (c.size() == most) theirs.insert(c.begin(), c.end());
  }
  std::vector<Candidate> out;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (channels[i].size() < most) {
      std::string lacks;
      int listed = 0;
      for (const std::string& ch : theirs) {
        if (channels[i].count(ch)) continue;
        if (listed++ == 4) {
          lacks += ", ...";
          break;
        }
        lacks += (lacks.empty() ? "" : ", ") + ch;
      }
      left_out->push_back(
          JobName(candidates[i].job_id) + " (" + std::to_string(channels[i].size()) +
          " channels where most members have " + std::to_string(most) + ": it lacks " + lacks +
          "; analysed with fewer channels, e.g. --channels)");
      continue;
    }
    out.push_back(std::move(candidates[i]));
  }
  return out;
}

std::vector<std::string> MissingValueNotes(const std::vector<Fingerprint>& members) {
  std::map<std::string, int> count;
  for (const Fingerprint& f : members) {
    for (const FingerprintValue& v : f.values) ++count[v.key];
  }
  std::vector<std::string> out;
  for (const auto& [key, c] : count) {
    if (c == static_cast<int>(members.size())) continue;
    const auto at = key.rfind('@');
    const std::string tau = key.substr(at + 1);
    out.push_back(key + ": " + std::to_string(c) + " of " + std::to_string(members.size()) +
                  " members reach " + (tau == "tau0" ? tau : tau.substr(0, tau.size() - 1) + " s") +
                  " (not in the baseline)");
  }
  return out;
}

std::string CurrentKey(const std::string& key, const std::string& estimator) {
  const auto space = key.rfind(' ');
  const auto at = key.rfind('@');
  if (space == std::string::npos || at == std::string::npos || at < space) return key;
  if (key.compare(space + 1, at - space - 1, "adev") != 0 || estimator == "adev") return key;
  return key.substr(0, space + 1) + estimator + key.substr(at);
}

}  // namespace mocapnoise::server
