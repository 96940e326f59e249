#pragma once
// Studies: recordings of one scene under several configurations (the paper's 2..N cameras of a
// type, §3.3), ordered by one label and compared curve by curve (docs/method.md §12).
//
// A member is given as plain curves and fitted models (StudyMember), not as an analysis run, so
// the same study is built from a fresh analysis (StudyMemberFromAnalysis) or from stored
// results (report::StudyMemberFromJson, the analysis JSON a server keeps for a job).
//
// The "more is worse" test (docs/method.md §12): for a numeric label, between each member and
// the next one up, at every octave tau (m = 1, 2, 4, ...) both curves have an EDF for, on
// every compared channel, H0: sigma_to <= r0 sigma_from (r0 = min_ratio) against
// sigma_to > r0 sigma_from. With s = d^2 ~ sigma^2 chi2_nu / nu, ln s has mean
// ln sigma^2 + psi(nu/2) - ln(nu/2) and variance psi'(nu/2) (digamma, trigamma), so
//   z = [ln(s_to) - b(nu_to) - ln(s_from) + b(nu_from) - 2 ln r0] / sqrt(psi'(nu_to/2) +
//        psi'(nu_from/2)),  b(nu) = psi(nu/2) - ln(nu/2),
// uses the same EDF as the curves' chi-square bounds. A step is an anomaly when z exceeds the
// Sidak critical value for the whole family of tests (every step, channel and tau), so the
// chance of any false alarm on a family without a fault is at most false_alarm.

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/stability.h"

namespace mocapnoise {

struct StudyChannel {
  std::string name;
  std::string unit;
  std::vector<DeviationPoint> curve;  // the compared estimator's curve
  std::optional<NoiseModel> fit;      // the member's fitted model, when it was fitted
};

struct StudyMember {
  std::string name;  // e.g. the file name
  std::map<std::string, std::string> labels;
  double rate_hz = 0;
  std::vector<StudyChannel> channels;  // channels with a curve
  // Channels the analysis reported without a curve: name -> reason.
  std::map<std::string, std::string> failed_channels;
};

struct StudyOptions {
  std::string by;       // the label that orders the members
  bool numeric = true;  // order by the label's number (needed for the more-is-worse test)
  Estimator estimator = Estimator::kOadev;
  // Channels compared; empty: those of the first member (every member must have them).
  std::vector<std::string> channels;
  double false_alarm = 0.01;  // family-wise false-alarm probability of the anomaly test
  double min_ratio = 1.1;     // r0: the smallest ADEV ratio worth reporting (>= 1)

  bool IsValid(std::string* error) const;
};

// A step up the label where the ADEV of `channel` grew beyond what chance explains, at the
// tau of the largest z; taus_s lists every tau of the step that passed the test.
struct MoreIsWorse {
  std::string channel;
  double tau_s = 0;
  size_t from = 0, to = 0;  // indices into Study::members
  double ratio = 0;         // dev_to / dev_from at tau_s
  double z = 0;
  std::vector<double> taus_s;
};

// The member with the lowest deviation of `channel` at a nominal tau (tau0, 1 s, 10 s; the
// curve point nearest in log tau, within a factor sqrt(2)).
struct RankEntry {
  std::string channel;
  double nominal_tau_s = 0;  // tau0 (1 / rate), 1 or 10
  double tau_s = 0;          // the curve's point
  size_t member = 0;         // index into Study::members
  double dev = 0;
};

// A member notably better ("drop", the paper's §4.2) or worse ("outlier": a configuration worse
// than both its neighbours) than both neighbours along a numeric label: at some octave tau,
// the steps to the member from each neighbour pass the more-is-worse statistic (with its
// min_ratio) in the same direction, beyond a Sidak critical value over every (member, channel,
// tau, direction) tested, so a family without such a member shows one with chance at most
// false_alarm. Reported at the tau of the largest z (the smaller of the two steps' z).
struct Extremum {
  enum class Kind { kDrop, kOutlier } kind = Kind::kDrop;
  std::string channel;
  size_t member = 0;
  double tau_s = 0;
  double ratio_prev = 0, ratio_next = 0;  // dev(member) / dev(neighbour below / above)
  double z = 0;
};

struct StudyTest {
  int64_t tests = 0;  // (step, channel, tau) comparisons made
  double per_test_alpha = 0;
  double z_critical = 0;
};

struct Study {
  std::vector<StudyMember> members;  // in label order
  std::vector<size_t> order;         // members[k] was input member order[k]
  std::vector<double> values;        // the numeric label of each member (numeric studies)
  std::vector<std::string> channels;
  std::vector<MoreIsWorse> anomalies;  // numeric studies only
  StudyTest test;
  std::vector<RankEntry> ranking;  // per channel and nominal tau
  std::vector<Extremum> extremes;  // numeric studies of 3 or more members only
  StudyTest extremes_test;
};

// Orders and checks the members and runs the test. Throws SpecError (the member set is the
// caller's choice, exit status 2) for invalid options and for a study that cannot be compared:
// fewer than two members, mixed sample rates or channel units, a member without the `by` label, a
// non-numeric or repeated value where a numeric order is needed, a member missing a compared
// channel (or whose analysis gave it no curve, with the reason).
Study BuildStudy(std::vector<StudyMember> members, const StudyOptions& options);

// The member of an analysis: its channels' `estimator` curves and fits.
StudyMember StudyMemberFromAnalysis(std::string name, std::map<std::string, std::string> labels,
                                    const AnalysisResult& result, Estimator estimator);

// The point of `curve` with a positive finite deviation nearest to tau_s in log tau, within a
// factor sqrt(2), or null (a nominal tau of a ranking or a fingerprint).
const DeviationPoint* NearestPoint(const std::vector<DeviationPoint>& curve, double tau_s);

// Exposed for tests: digamma and trigamma of x > 0, and the standard normal upper quantile
// (z with P(Z > z) = p, 0 < p < 1).
double Digamma(double x);
double Trigamma(double x);
double NormalUpperQuantile(double p);
// Sidak: the per-test level 1 - (1 - family_alpha)^(1/tests) that holds the chance of any false
// alarm among `tests` independent tests at family_alpha (computed without cancellation).
double SidakPerTestAlpha(double family_alpha, double tests);

}  // namespace mocapnoise
