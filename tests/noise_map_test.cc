// The noise map (issue 15, acceptance 4): a simulated floor of 25 static markers on a 5 x 5
// grid whose white level grows with the distance from a centre placed off the grid (so that one
// corner is the farthest), plus a random walk. Over 20 seeds the map's ordering and its worst
// place must match the truth, which is the simulated white level (ADEV at tau0 of white
// position noise of variance sigma^2 per frame is sigma; h_0 = 2 sigma^2 tau0).

#include "mocapnoise/noise_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "mocapnoise/error.h"
#include "mocapnoise/report/noise_map_json.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {
namespace {

constexpr double kRateHz = 100;

struct Floor {
  Recording rec;
  std::vector<double> sigma_mm;  // per marker
  size_t worst = 0;
};

// sigma grows with the squared distance from (400, 250) mm: 0.02 mm there, x8 at 3 m.
double SigmaAt(double x, double y) {
  const double d_m = std::hypot(x - 400, y - 250) / 1000;
  return 0.02 * (1 + 0.8 * d_m * d_m);
}

Floor SimulateFloor(uint64_t seed, int64_t frames) {
  Floor f;
  f.rec.path = "floor.c3d";
  f.rec.format = RecordingFormat::kSimulated;
  f.rec.rate_hz = kRateHz;
  f.rec.frames = size_t(frames);
  Rng rng(seed);
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double x = -2000 + 1000.0 * i, y = -2000 + 1000.0 * j, z = 20 + 10.0 * (i + j);
      const double sigma = SigmaAt(x, y);
      f.sigma_mm.push_back(sigma);
      MarkerTrack m;
      m.label = "F" + std::to_string(i) + std::to_string(j);
      double walk[3] = {0, 0, 0};
      const double walk_step = 0.002 * sigma;  // a slow random walk under the white level
      for (int64_t k = 0; k < frames; ++k) {
        for (double& w : walk) w += walk_step * rng.Normal();
        m.x.push_back(x + walk[0] + sigma * rng.Normal());
        m.y.push_back(y + walk[1] + sigma * rng.Normal());
        m.z.push_back(z + walk[2] + sigma * rng.Normal());
        m.flags.push_back(kSampleValid);
      }
      f.rec.markers.push_back(std::move(m));
    }
  }
  f.worst = size_t(std::max_element(f.sigma_mm.begin(), f.sigma_mm.end()) - f.sigma_mm.begin());
  return f;
}

std::vector<double> Ranks(const std::vector<double>& v) {
  std::vector<size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (size_t i = 0; i < idx.size(); ++i) r[idx[i]] = double(i);
  return r;
}

double Spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> ra = Ranks(a), rb = Ranks(b);
  double d2 = 0;
  for (size_t i = 0; i < a.size(); ++i) d2 += (ra[i] - rb[i]) * (ra[i] - rb[i]);
  const double n = double(a.size());
  return 1 - 6 * d2 / (n * (n * n - 1));
}

TEST(NoiseMap, OrderingAndWorstPlaceMatchTheTruthOverSeeds) {
  int worst_right = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Floor f = SimulateFloor(seed, 6000);
    AnalysisSpec spec;
    spec.hampel.enabled = false;
    ProgressSink sink;
    const NoiseMap map = MapNoise({f.rec}, spec, {1 / kRateHz, 0.1}, sink);
    ASSERT_EQ(map.places.size(), 25U);
    std::vector<double> adev;
    for (size_t i = 0; i < 25; ++i) {
      const NoiseMapPlace& p = map.places[i];
      EXPECT_EQ(p.label, f.rec.markers[i].label);
      EXPECT_NEAR(p.mean_mm[0], f.rec.markers[i].x[0], 5 * f.sigma_mm[i] + 1);
      adev.push_back(p.adev_mm[0]);
      // Each place's level near its truth: 3 axes x 6000 frames give about 1 % scatter.
      EXPECT_NEAR(p.adev_mm[0] / f.sigma_mm[i], 1.0, 0.05) << p.label << " seed " << seed;
    }
    const double rho = Spearman(adev, f.sigma_mm);
    EXPECT_GT(rho, 0.98) << "seed " << seed;
    // Every pair whose truths differ by more than 5 % is in the right order.
    for (size_t i = 0; i < 25; ++i) {
      for (size_t j = 0; j < 25; ++j) {
        if (f.sigma_mm[i] > 1.05 * f.sigma_mm[j]) {
          EXPECT_GT(adev[i], adev[j]) << map.places[i].label << " vs " << map.places[j].label;
        }
      }
    }
    worst_right += map.adev[0].worst == f.worst;
    const double true_ratio = *std::max_element(f.sigma_mm.begin(), f.sigma_mm.end()) /
                              *std::min_element(f.sigma_mm.begin(), f.sigma_mm.end());
    EXPECT_NEAR(map.adev[0].ratio / true_ratio, 1.0, 0.08) << "seed " << seed;
    EXPECT_NEAR(map.taus_s[0], 0.01, 1e-12);
    EXPECT_NEAR(map.taus_s[1], 0.1, 1e-12);
  }
  EXPECT_EQ(worst_right, 20);
}

TEST(NoiseMap, FittedWhiteLevelMapsToo) {
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    const Floor f = SimulateFloor(100 + seed, 8000);
    AnalysisSpec spec;
    spec.hampel.enabled = false;
    spec.fit = FitOptions{};
    spec.fit->seed = seed;
    spec.fit->gm = 0;
    spec.fit->sin = 0;
    spec.fit->bootstrap = 0;
    ProgressSink sink;
    const NoiseMap map = MapNoise({f.rec}, spec, {1 / kRateHz}, sink);
    ASSERT_TRUE(map.h_0 && map.h_m2);
    EXPECT_EQ(map.h_0->worst, f.worst) << "seed " << seed;
    std::vector<double> h0;
    for (size_t i = 0; i < 25; ++i) {
      h0.push_back(*map.places[i].h_0);
      const double truth = 2 * f.sigma_mm[i] * f.sigma_mm[i] / kRateHz;
      EXPECT_NEAR(*map.places[i].h_0 / truth, 1.0, 0.1) << map.places[i].label;
    }
    EXPECT_GT(Spearman(h0, f.sigma_mm), 0.97);
    // The floor has no random walk: a fitted h_-2 the fit does not see counts as 0, so the map
    // names no worst place for it (the outside tester's map named one for 7e-9 mm^2/s).
    EXPECT_EQ(map.h_m2->max, 0.0) << "seed " << seed;
    const nlohmann::json j = report::NoiseMapToJson(map);
    EXPECT_TRUE(j["h_m2_spread_mm2_per_s"]["worst"].is_null()) << j["h_m2_spread_mm2_per_s"];
    EXPECT_EQ(j["schema"], "mocapnoise.noise_map/1");
    EXPECT_EQ(j["adev_spread_mm"][0]["worst"], f.rec.markers[f.worst].label);
    EXPECT_EQ(j["places"].size(), 25U);
  }
}

TEST(NoiseMap, SeveralRecordingsAreOneMapAndBadInputIsRefused) {
  Floor a = SimulateFloor(7, 3000), b = SimulateFloor(8, 3000);
  b.rec.path = "second.c3d";
  for (MarkerTrack& m : b.rec.markers) {
    for (double& x : m.x) x += 10000;  // another place
  }
  AnalysisSpec spec;
  ProgressSink sink;
  const NoiseMap map = MapNoise({a.rec, b.rec}, spec, {0.01}, sink);
  ASSERT_EQ(map.places.size(), 50U);
  EXPECT_EQ(map.places[25].label, "second.c3d:F00");
  EXPECT_THROW(MapNoise({}, spec, {0.01}, sink), SpecError);
  EXPECT_THROW(MapNoise({a.rec}, spec, {}, sink), SpecError);
  EXPECT_THROW(MapNoise({a.rec}, spec, {-1}, sink), SpecError);
  // The second file's marker slides 50 mm: its not-static warning names that file (issue 15).
  Recording moving = b.rec;
  for (size_t k = 0; k < moving.frames; ++k)
    moving.markers[3].x[k] += 50.0 * double(k) / double(moving.frames);
  const NoiseMap moved = MapNoise({a.rec, moving}, spec, {0.01}, sink);
  bool named = false;
  for (const std::string& w : moved.warnings) {
    if (w.find("not static") == std::string::npos) continue;
    EXPECT_EQ(w.rfind("second.c3d: ", 0), 0U) << w;
    named = true;
  }
  EXPECT_TRUE(named) << testing::PrintToString(moved.warnings);
  Recording one = a.rec;
  one.markers.resize(1);
  EXPECT_THROW(MapNoise({one}, spec, {0.01}, sink), InputError);
}

// An outside tester's find: a figure that is 0 at some place (no random walk there) printed
// "max_over_min": 0, and one 0 everywhere still named a worst place.
TEST(NoiseMap, ASpreadWithAZeroHasNoRatioAndAllZeroNoWorstPlace) {
  NoiseMap map;
  for (const char* label : {"A", "B", "C"}) {
    NoiseMapPlace p;
    p.label = label;
    map.places.push_back(p);
  }
  map.taus_s = {};
  map.h_0 = NoiseMapSpread{1e-6, 2e-6, 4e-6, 4, 2, 0};
  map.h_m2 = NoiseMapSpread{0, 1e-9, 3e-9, 0, 1, 0};
  nlohmann::json j = report::NoiseMapToJson(map);
  EXPECT_EQ(j["h_0_spread_mm2_s"]["max_over_min"], 4) << j.dump();
  EXPECT_EQ(j["h_0_spread_mm2_s"]["worst"], "C") << j.dump();
  EXPECT_TRUE(j["h_m2_spread_mm2_per_s"]["max_over_min"].is_null()) << j.dump();
  EXPECT_EQ(j["h_m2_spread_mm2_per_s"]["worst"], "B") << j.dump();
  map.h_m2 = NoiseMapSpread{0, 0, 0, 0, 0, 0};
  j = report::NoiseMapToJson(map);
  EXPECT_TRUE(j["h_m2_spread_mm2_per_s"]["worst"].is_null()) << j.dump();
  // The table's words (issue 15): no place named when there is nothing to be worst at.
  EXPECT_EQ(report::SpreadWords(*map.h_0, map, "h_0"), "x4, worst C");
  EXPECT_EQ(report::SpreadWords(NoiseMapSpread{0, 1e-9, 3e-9, 0, 1, 0}, map, "h_-2"),
            "0 at A, worst B");
  EXPECT_EQ(report::SpreadWords(*map.h_m2, map, "h_-2"), "no worst place: every h_-2 is 0");
}

}  // namespace
}  // namespace mocapnoise
