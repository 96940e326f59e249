// Recovery of known rigid-body noise (issue 15 acceptance 1): 20 synthetic bodies of 3-5
// markers with per-axis white and random-walk rotation and translation noise plus white marker
// noise. The truth at tau0 and h_0 come from the models and the closed-form least-squares
// propagation of marker noise (rotation sigma^2 (J^-1)_aa, J = sum |s|^2 I - s s^T over the
// centred shape; translation sigma^2 / n), not from our own earlier output. The orientation
// and translation ADEV at tau0 and the fitted h_0 must hold the truth inside their own 95 %
// intervals in >= 90 % of cases (and the orientation ADEV at m >= 1024, where the random walk
// dominates), and the mean squared fit residual match sigma^2 (3n - 6) / n.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"
#include "mocapnoise/simulate_body.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 120;
constexpr int64_t kFrames = int64_t{1} << 15;  // 273 s
constexpr double kMarkerNoiseMm = 0.01;

// A random shape of n markers expressed in its principal axes (largest spread on x), with the
// spreads at least 1.5x apart so that the body axes are well defined. Independent of the code
// under test: Eigen's eigen-decomposition of the test's own scatter matrix.
std::vector<Eigen::Vector3d> PrincipalShape(Rng& rng, int n) {
  while (true) {
    std::vector<Eigen::Vector3d> s;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      s.emplace_back(160 * rng.Uniform() - 80, 100 * rng.Uniform() - 50, 60 * rng.Uniform() - 30);
      c += s.back() / n;
    }
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (Eigen::Vector3d& p : s) {
      p -= c;
      scatter += p * p.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    const Eigen::Vector3d& ev = eig.eigenvalues();  // ascending
    // Three markers are planar (ev(0) = 0); more must not be nearly so.
    if (ev(2) < 1.5 * ev(1) || ev(1) < 1.5 * ev(0) || ev(1) < 0.05 * ev(2)) continue;
    if (n > 3 && ev(0) < 0.01 * ev(2)) continue;
    Eigen::Matrix3d axes;
    axes << eig.eigenvectors().col(2), eig.eigenvectors().col(1), eig.eigenvectors().col(0);
    for (Eigen::Vector3d& p : s) p = axes.transpose() * p;
    return s;
  }
}

NoiseModel WhitePlusRandomWalk(double sigma, double crossover_s) {
  NoiseModel m;
  m.h_0 = 2 * sigma * sigma / kRateHz;  // white of variance sigma^2 per frame
  // Random walk AVAR (2 pi^2 / 3) h_-2 tau equals the white h_0 / (2 tau) at the crossover.
  m.h_m2 = m.h_0 / (2 * crossover_s * crossover_s * 2 * M_PI * M_PI / 3);
  return m;
}

struct Counts {
  int inside = 0, cases = 0;
  std::string misses;
  void Check(bool in, const std::string& what) {
    ++cases;
    inside += in;
    if (!in) misses += "\n  " + what;
  }
};

TEST(RigidBodyRecovery, OrientationAndTranslationNoiseWithinTheirOwnIntervals) {
  Counts rot_adev, rot_h0, trans_adev, trans_h0, rot_long;
  ModelGrid grid;
  grid.tau0_s = 1 / kRateHz;
  const double tau0[] = {grid.tau0_s};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    Rng rng(seed);
    const int n = 3 + int(seed % 3);
    const std::vector<Eigen::Vector3d> shape = PrincipalShape(rng, n);
    RigidBodySimulation sim;
    for (const Eigen::Vector3d& p : shape) sim.shape_mm.push_back({p.x(), p.y(), p.z()});
    for (int a = 0; a < 3; ++a) {
      sim.rotation[a] = WhitePlusRandomWalk(1e-4 * (1 + 0.5 * a), 5 + 5 * a);  // rad
      sim.translation[a] = WhitePlusRandomWalk(0.02 * (1 + 0.5 * a), 10);      // mm
    }
    sim.marker_noise_mm = kMarkerNoiseMm;
    sim.rate_hz = kRateHz;
    sim.frames = kFrames;
    sim.seed = 7919 * seed;
    const Recording rec = SimulateRigidBody(sim);

    AnalysisSpec spec;
    spec.bodies = {{"B", {}}};
    for (const MarkerTrack& m : rec.markers) spec.bodies[0].markers.push_back(m.label);
    spec.channels = {"B.rx", "B.ry", "B.rz", "B.tx", "B.ty", "B.tz", "B.fit_rms"};
    spec.curve.confidence = 0.95;
    spec.fit = FitOptions{};
    spec.fit->seed = seed;
    // The truth's structure (white + random walk, no Gauss-Markov or sinusoid terms): the
    // coefficients are compared, not the model-order choice (fit_test and recovery_test).
    spec.fit->gm = 0;
    spec.fit->sin = 0;
    ProgressSink sink;
    const AnalysisResult r = Analyze(rec, spec, sink);

    // Marker noise through the least-squares fit (shape centred, in its principal axes).
    Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& s : shape) {
      j += s.squaredNorm() * Eigen::Matrix3d::Identity() - s * s.transpose();
    }
    const Eigen::Vector3d rot_marker_var = kMarkerNoiseMm * kMarkerNoiseMm * j.inverse().diagonal();
    const double trans_marker_var = kMarkerNoiseMm * kMarkerNoiseMm / n;
    const double white_per_h0 = WhiteAvar(grid.tau0_s, grid);

    for (int c = 0; c < 6; ++c) {
      const ChannelResult& ch = r.channels.at(c);
      const bool rot = c < 3;
      const int a = c % 3;
      const NoiseModel& model = rot ? sim.rotation[a] : sim.translation[a];
      const double scale = rot ? 1e6 : 1;  // rad^2 -> mrad^2
      const double marker_var = rot ? rot_marker_var(a) : trans_marker_var;
      const double avar0 = scale * (TotalAvar(model, tau0, grid)[0] + marker_var);
      const double h0 = scale * (model.h_0 + marker_var / white_per_h0);
      const std::string tag = ch.name + " seed " + std::to_string(seed);
      const DeviationPoint& p = ch.curves.at(0).second.at(0);
      ASSERT_EQ(p.m, 1);
      const double dev0 = std::sqrt(avar0);
      (rot ? rot_adev : trans_adev)
          .Check(dev0 >= p.lo && dev0 <= p.hi, tag + ": ADEV(tau0) truth " + std::to_string(dev0) +
                                                   " outside [" + std::to_string(p.lo) + ", " +
                                                   std::to_string(p.hi) + "]");
      // The bounds at long tau too, where the random walk dominates and few terms are left
      // (outside tester: 88-92 % at m = 1024-8192 in 60 cases; the claim is 95 %).
      for (const DeviationPoint& q : ch.curves.at(0).second) {
        if (!rot || q.m < 1024) continue;
        const double tau[] = {q.tau_s};
        const double dev = std::sqrt(scale * (TotalAvar(model, tau, grid)[0] + marker_var / q.m));
        rot_long.Check(dev >= q.lo && dev <= q.hi,
                       tag + ": ADEV(m=" + std::to_string(q.m) + ") truth " + std::to_string(dev) +
                           " outside [" + std::to_string(q.lo) + ", " + std::to_string(q.hi) + "]");
      }
      ASSERT_TRUE(ch.fit && ch.fit->has_ci) << tag;
      const Interval ci = ch.fit->ci_h_0;
      (rot ? rot_h0 : trans_h0)
          .Check(h0 >= ci.lo && h0 <= ci.hi, tag + ": h0 truth " + std::to_string(h0) +
                                                 " outside [" + std::to_string(ci.lo) + ", " +
                                                 std::to_string(ci.hi) + "]");
    }
    // Residual: 3n coordinates less 6 pose parameters per frame carry the marker noise, so
    // E[fit_rms^2] = sigma^2 (3n - 6) / n (the shape's own 3n - 6 parameters over 2^15 frames
    // change that by 3e-5).
    EXPECT_EQ(r.channels.at(6).unit, "mm");
    const BodyMotion motion = FitRigidBody(rec, spec.bodies[0]);
    double mean_sq = 0;
    for (double v : motion.fit_rms_mm) mean_sq += v * v / double(kFrames);
    const double want = kMarkerNoiseMm * kMarkerNoiseMm * (3.0 * n - 6) / n;
    EXPECT_NEAR(mean_sq / want, 1.0, 0.02) << "seed " << seed << ", " << n << " markers";
  }
  const std::pair<const char*, const Counts*> all[] = {{"orientation ADEV(tau0)", &rot_adev},
                                                       {"orientation h0", &rot_h0},
                                                       {"translation ADEV(tau0)", &trans_adev},
                                                       {"translation h0", &trans_h0},
                                                       {"orientation ADEV(m >= 1024)", &rot_long}};
  for (const auto& [what, c] : all) {
    std::printf("%s: %d/%d inside%s\n", what, c->inside, c->cases, c->misses.c_str());
    EXPECT_GE(c->inside, int(0.9 * c->cases));
  }
}

}  // namespace
}  // namespace mocapnoise
