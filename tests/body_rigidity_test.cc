// A marker set that is not rigid (outside tester of issue 15: RSHO, RHIP, RTHI, RHEE of a
// walking subject gave fit_rms 16 mm and no word of it): FitRigidBody warns when fit_rms is more
// than 20 times the markers' own noise (their HDEV at tau0), and stays quiet for rigid bodies,
// still or turning and walking smoothly, over many seeds. And a shape whose axes the recording
// does not fix (a square plate) is warned of.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "mocapnoise/body.h"
#include "mocapnoise/simulate_body.h"

namespace mocapnoise {
namespace {

// A rigid body with 0.05 mm marker noise and a little orientation random walk, turning
// smoothly by up to `turn_rad` about a lab axis through (500, 300, 900) mm at 0.5 Hz and
// walking 300 mm along x over the recording (a body in motion, as in a gait trial).
Recording Body(uint64_t seed, double turn_rad) {
  RigidBodySimulation s;
  s.shape_mm = {{0, 0, 0}, {110, 5, 0}, {20, 90, 10}, {80, 70, -30}};
  s.marker_noise_mm = 0.05;
  for (NoiseModel& m : s.rotation) m.h_m2 = 1e-8;  // rad^2/s
  s.frames = 3000;
  s.seed = seed;
  Recording rec = SimulateRigidBody(s);
  const Eigen::Vector3d centre(500, 300, 900), axis = Eigen::Vector3d(1, 2, 2).normalized();
  for (size_t k = 0; k < rec.frames; ++k) {
    const double t_s = double(k) / rec.rate_hz;
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(turn_rad * std::sin(M_PI * t_s), axis).toRotationMatrix();
    const Eigen::Vector3d walk(turn_rad > 0 ? 300 * double(k) / double(rec.frames) : 0, 0, 0);
    for (MarkerTrack& m : rec.markers) {
      const Eigen::Vector3d p =
          r * (Eigen::Vector3d(m.x[k], m.y[k], m.z[k]) - centre) + centre + walk;
      m.x[k] = p.x();
      m.y[k] = p.y();
      m.z[k] = p.z();
    }
  }
  return rec;
}

BodyDefinition Definition() { return {"B", {"M1", "M2", "M3", "M4"}}; }

bool Warned(const BodyMotion& b) {
  for (const std::string& w : b.warnings) {
    if (w.find("do not move as one rigid body") != std::string::npos) return true;
  }
  return false;
}

TEST(BodyRigidity, RigidBodiesStillOrMovingGiveNoWarning) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    for (double turn : {0.0, 0.3, 1.0}) {
      const BodyMotion b = FitRigidBody(Body(seed, turn), Definition());
      EXPECT_FALSE(Warned(b)) << "seed " << seed << " turn " << turn << ": "
                              << (b.warnings.empty() ? "" : b.warnings[0]);
    }
  }
}

TEST(BodyRigidity, AMarkerSlidingOnTheBodyIsWarnedOf) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    for (double turn : {0.0, 0.3}) {
      Recording rec = Body(seed, turn);
      // M1 slides 10 mm back and forth once a second on the body: skin, not a rigid cluster.
      for (size_t k = 0; k < rec.frames; ++k) {
        rec.markers[0].x[k] += 10 * std::sin(2 * M_PI * double(k) / rec.rate_hz);
      }
      const BodyMotion b = FitRigidBody(rec, Definition());
      EXPECT_TRUE(Warned(b)) << "seed " << seed << " turn " << turn << " fit_rms "
                             << b.overall_fit_rms_mm;
      if (!b.warnings.empty()) {
        EXPECT_NE(b.warnings.back().find("B: fit_rms "), std::string::npos) << b.warnings.back();
        EXPECT_NE(b.warnings.back().find("times the markers' own noise (HDEV at tau0 0.0"),
                  std::string::npos)
            << b.warnings.back();
      }
    }
  }
}

// A square plate (two equal principal spreads) leaves its x and y axes to the noise of each
// recording, so B.rx and B.ry split the noise arbitrarily (outside tester of issue 15: compare
// raised false alarms between four recordings of one plate): a warning says so. A plate 2 %
// off square, the precision of a hand-made one, has axes the recording fixes: no warning.
std::string LooseAxesWarning(double y_stretch, uint64_t seed) {
  RigidBodySimulation s;
  s.shape_mm = {{-50, -50 * y_stretch, 0},
                {50, -50 * y_stretch, 0},
                {50, 50 * y_stretch, 0},
                {-50, 50 * y_stretch, 0}};
  s.marker_noise_mm = 0.02;
  s.frames = 3000;
  s.seed = seed;
  const BodyMotion b = FitRigidBody(SimulateRigidBody(s), Definition());
  for (const std::string& w : b.warnings) {
    if (w.find("spread almost equally") != std::string::npos) return w;
  }
  return "";
}

TEST(BodyRigidity, AxesASymmetricShapeDoesNotFixAreWarnedOf) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const std::string square = LooseAxesWarning(1.0, seed);
    EXPECT_NE(square.find("B: its markers spread almost equally along its x and y axes (RMS 50 and "
                          "50 mm)"),
              std::string::npos)
        << "seed " << seed << ": " << square;
    EXPECT_NE(square.find("how the noise splits between B.rx and B.ry"), std::string::npos)
        << square;
    EXPECT_EQ(LooseAxesWarning(0.98, seed), "") << "seed " << seed;
    EXPECT_EQ(LooseAxesWarning(0.9, seed), "") << "seed " << seed;
  }
}

}  // namespace
}  // namespace mocapnoise
