#pragma once
// The simulated room of the room-check tests (monitor_test, room_short_session_test,
// room_warn_rate_test): its nominal session and how much sessions vary.

#include "mocapnoise/model.h"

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

}  // namespace mocapnoise::test
