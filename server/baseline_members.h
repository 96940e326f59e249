#pragma once
// Which of a room's jobs a baseline is made from, and why it leaves the others out
// (docs/method.md §13): the members are SUCCEEDED static sessions that computed the
// baseline's curve and were analysed with the same fingerprint words, one job per recording
// (a re-analysis is no new session) and of about one length; every other job of the selection
// is listed with its reason. Also the fingerprint keys of stored records named after their
// estimator.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "convert.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/stability.h"
#include "store/job_store.h"

namespace mocapnoise::server {

struct BaselineQuery;

// The analysis words that move a fingerprint value of `estimator`'s curve, "--taus octave"
// each, in CurveWords' order: --taus, --data-type, --hampel, --unit, --rate, --resample and
// --max-gap always; --totdev-bias-correction only on totdev, --alpha only on totdev with the
// bias correction (the correction depends on the noise type). --confidence moves only the
// bounds, and every other option (fit, PSD, static check, dynamic) no curve at all.
std::vector<std::string> FingerprintWords(const pb::AnalysisSpec& spec, Estimator estimator);

// CurveWords(spec) as "--word value" strings.
std::vector<std::string> SpecWords(const pb::AnalysisSpec& spec);

// The same filter over stored "--word value" strings (a baseline stored before it was
// narrowed keeps every curve word).
std::vector<std::string> FingerprintWords(const std::vector<std::string>& words,
                                          Estimator estimator);

// The fingerprint words as the analysis used them, so an option that changes no value does not
// switch a check off: --unit and --rate name the unit and rate the analysis read (`analysis`'
// input.unit and input.rate_hz: "--unit mm" whether given or from the file; left as they are
// when the document lacks them), --max-gap is dropped without --resample (it bridges resampled
// cells only), and a totdev bias correction with a fixed --alpha above -1 is off (it applies at
// alpha <= -1 only, core/stability/confidence.cc; alpha -2 and below share one factor).
std::vector<std::string> EffectiveWords(const std::vector<std::string>& words,
                                        const nlohmann::json& analysis);

// Whether the analysis computed a curve of `estimator` ("oadev") for some channel.
bool HasCurve(const nlohmann::json& analysis, const std::string& estimator);

// "" when the two lists agree, else the first word that differs: "--hampel off where the
// baseline has --hampel 1s,5" (`base_has` names the other side: "the baseline has").
std::string DifferingWord(const std::vector<std::string>& words,
                          const std::vector<std::string>& base_words, const std::string& base_has);

// Why a job's fingerprint words differ from a baseline's, "" when they agree: "recorded at
// 120 Hz; the members are 100 Hz" when the rates differ and the job gave no --rate (the rate is
// the file's), the units named plainly when one side's files name none, else "analysed with "
// + DifferingWord(words, base_words, base_has). `base` names the other side ("the members").
std::string AnalysedDifferently(const std::vector<std::string>& words,
                                const std::vector<std::string>& base_words,
                                const std::string& base_has, const std::string& base,
                                bool rate_given);

struct BaselineMembers {
  std::vector<int64_t> ids;              // oldest first
  std::vector<nlohmann::json> analyses;  // their stored results, alike
  std::vector<std::string> digests;      // their recordings (RecordingDigest), alike
  std::vector<std::string> words;        // the fingerprint words they share
  // "jobs/7 (FAILED: ...)", "jobs/9 (its check was alert: ...)", ... newest first.
  std::vector<std::string> left_out;
  // With --last N: the walk stopped at N members (older jobs of the selection were not seen).
  bool stopped_at_last = false;
};

// Throws SpecError when fewer than CheckOptions::min_members remain, saying why the others
// were left out ("6 jobs with fail=1, all FAILED"), StoreError when the store fails.
BaselineMembers ChooseMembers(JobStore& store, const BaselineQuery& query);

// Why a recording's analysis is no noise measurement of its room (the markers moved), or "".
std::string NotStatic(const nlohmann::json& analysis);

// "baseline=2026-12, the last 5": the selection in words.
std::string Selection(const BaselineQuery& query);

// A member more than this factor shorter or longer than the members' median length is left out:
// a fingerprint value's spread is that of sessions of one length (and a much shorter one lacks
// the long taus).
inline constexpr double kMemberLengthFactor = 2.0;

// The SHA-256 of the job's recording: the upload's (stored with the job), else the recording
// file's (streams, jobs stored before the digest was); "" when neither can be read.
std::string RecordingDigest(const JobRecord& job, const JobMeta& meta);

// The reader's warning that the file ends before the frames it declares, or "".
std::string TruncationWarning(const nlohmann::json& analysis);

// frames / rate_hz of the analysed recording; 0 when the document lacks them.
double RecordingLengthS(const nlohmann::json& analysis);

struct Candidate {
  int64_t job_id = 0;
  double length_s = 0;
  std::string digest;
  std::vector<ChannelValue> values;
};

// Leaves out the candidates whose length is off the median by more than kMemberLengthFactor,
// each with why in `left_out`.
std::vector<Candidate> OfOneLength(std::vector<Candidate> candidates,
                                   std::vector<std::string>* left_out);

// Leaves out the candidates with fewer channels than most have (a member analysed with
// --channels M1 beside members of M1 and M2), each with why in `left_out`, so one such job does
// not narrow every value of the baseline to its channels. `majority`: the channel count of
// most candidates, found when 0 and kept, so the older jobs a --last N walk adds are judged by
// the newest N's majority.
std::vector<Candidate> OfMostChannels(std::vector<Candidate> candidates,
                                      std::vector<std::string>* left_out, size_t* majority);

// "x oadev@10s: 7 of 8 members reach 10 s (not in the baseline)" for each key some members lack.
std::vector<std::string> MissingValueNotes(const std::vector<Fingerprint>& members);

// A key of a record stored before keys named their estimator ("x adev@1s" of an oadev baseline)
// as it is named now ("x oadev@1s").
std::string CurrentKey(const std::string& key, const std::string& estimator);

}  // namespace mocapnoise::server
