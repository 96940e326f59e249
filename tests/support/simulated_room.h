#pragma once
// The simulated room of the room-check tests (monitor_test, room_short_session_test,
// room_warn_rate_test): its nominal session, how much sessions vary, and a session's
// fingerprint as a job's analysis gives it.

#include <cmath>
#include <cstdint>

#include "mocapnoise/analysis.h"
#include "mocapnoise/model.h"
#include "mocapnoise/monitor.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/study.h"

namespace mocapnoise::test {

// The paper's Table A1 b) T40 y1 3-camera row without its negligible flicker and violet terms.
inline NoiseModel RoomModel() {
  NoiseModel m;
  m.h_m2 = 6.34e-8;
  m.h_0 = 2.06e-6;
  m.gauss_markov = {{2.03e-2, 0.1}, {5.74e-3, 3.62}};
  return m;
}

// The log-SD of h_0 and h_-2 between sessions (ADEV then varies by about half of it).
inline constexpr double kSessionSpread = 0.05;

// One in-control session's model: h_-2 and h_0 drawn log-normal with kSessionSpread, each
// Gauss-Markov q_c with half of it (in that order from `rng`).
inline NoiseModel VariedSession(Rng& rng) {
  NoiseModel m = RoomModel();
  m.h_m2 *= std::exp(kSessionSpread * rng.Normal());
  m.h_0 *= std::exp(kSessionSpread * rng.Normal());
  for (GaussMarkovTerm& g : m.gauss_markov) g.qc *= std::exp(kSessionSpread / 2 * rng.Normal());
  return m;
}

// The OADEV fingerprint of a one-marker recording of `m` (`duration_s` at the default rate).
inline Fingerprint SessionFingerprint(const NoiseModel& m, double duration_s, uint64_t seed) {
  SimulationOptions so;
  so.duration_s = duration_s;
  so.markers = 1;
  so.seed = seed;
  const Recording rec = SimulateRecording(m, so);
  AnalysisSpec spec;
  spec.threads = 1;
  ProgressSink sink;
  const AnalysisResult r = Analyze(rec, spec, sink);
  return FingerprintOf(StudyMemberFromAnalysis("session", {}, r, Estimator::kOadev),
                       Estimator::kOadev);
}

}  // namespace mocapnoise::test
