// Real-recording handling against synthetic truth: time columns (names, units, regular with
// missing samples, irregular refused, resampling), units from headers, the static check and
// per-channel outcomes; TRC Time columns checked the same way.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "mocapnoise/analysis.h"
#include "mocapnoise/error.h"
#include "mocapnoise/io.h"
#include "mocapnoise/static_check.h"

namespace mocapnoise {
namespace {

std::string Csv(const std::string& header, const std::vector<double>& t,
                const std::vector<double>& v) {
  std::string s = header + "\n";
  char buf[64];
  for (size_t i = 0; i < t.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.9g,%.9g\n", t[i], v[i]);
    s += buf;
  }
  return s;
}

TEST(TimeColumn, NamesAndUnitsGiveTheRate) {
  std::vector<double> v = {1, 2, 1, 2, 1, 2};
  for (auto [header, scale] :
       {std::pair{"t_s,gyro_x_dps", 1.0}, std::pair{"time_ms,gyro_x_dps", 1e3},
        std::pair{"Time (s),gyro_x_dps", 1.0}, std::pair{"timestamp_us,gyro_x_dps", 1e6}}) {
    std::vector<double> t;
    for (int i = 0; i < 6; ++i) t.push_back(scale * (5 + i * 0.004));  // 250 Hz
    Recording rec = ReadCsv(Csv(header, t, v), "a.csv");
    SCOPED_TRACE(header);
    EXPECT_NEAR(rec.rate_hz, 250.0, 1e-6);
    ASSERT_EQ(rec.columns.size(), 1u);  // the time column is no data
    EXPECT_EQ(rec.columns[0].unit, "°/s");
    ASSERT_TRUE(rec.timing);
    EXPECT_EQ(rec.timing->off_grid, 0);
  }
}

TEST(TimeColumn, FrameNumbersNeedARateAndMissingFramesAreGaps) {
  std::vector<double> frames = {10, 11, 12, 15, 16}, v = {1, 2, 3, 4, 5};
  EXPECT_THROW(ReadCsv(Csv("Frame,acc_x_g", frames, v), "f.csv"), InputError);
  ReadOptions o;
  o.rate_hz = 100;
  Recording rec = ReadCsv(Csv("Frame,acc_x_g", frames, v), "f.csv", o);
  EXPECT_EQ(rec.rate_hz, 100);
  ASSERT_EQ(rec.frames, 7u);  // 10..16
  const std::vector<double>& x = rec.columns[0].values;
  EXPECT_EQ(x[2], 3);
  EXPECT_TRUE(std::isnan(x[3]) && std::isnan(x[4]));
  EXPECT_EQ(x[5], 4);
  EXPECT_EQ(rec.timing->missing_samples, 2);
  EXPECT_EQ(rec.columns[0].unit, "g");
}

TEST(TimeColumn, JitterWithinToleranceIsRegular) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  std::vector<double> t, v;
  for (int i = 0; i < 1000; ++i) {
    if (i == 500) continue;  // one missing sample
    t.push_back(0.01 * (i + jitter(rng)));
    v.push_back(i % 7);
  }
  Recording rec = ReadCsv(Csv("time,v", t, v), "j.csv");
  EXPECT_NEAR(rec.rate_hz, 100.0, 0.05);
  EXPECT_EQ(rec.frames, 1000u);
  EXPECT_TRUE(std::isnan(rec.columns[0].values[500]));
  EXPECT_EQ(rec.columns[0].values[501], 501 % 7);
}

TEST(TimeColumn, IrregularTimesAreRefusedOrResampled) {
  // Bursts: three samples 2 ms apart, then 45 ms of nothing (a 49 ms period, no whole multiple
  // of 2 ms), 200 bursts; value = burst number, so every resampled cell's mean is known.
  std::vector<double> t, v;
  for (int b = 0; b < 200; ++b) {
    for (int k = 0; k < 3; ++k) {
      t.push_back(0.049 * b + 0.002 * k);
      v.push_back(b);
    }
  }
  try {
    ReadCsv(Csv("t_s,temp_C", t, v), "burst.csv");
    FAIL() << "irregular times were accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("burst.csv"), std::string::npos) << what;
    EXPECT_NE(what.find("median 2 ms"), std::string::npos) << what;
    EXPECT_NE(what.find("max 45 ms"), std::string::npos) << what;
    EXPECT_NE(what.find("--resample"), std::string::npos) << what;
  }
  ReadOptions o;
  o.resample_hz = 100;
  o.max_gap_s = 0.03;  // 3 cells: the 4 empty cells after the first burst stay a gap
  Recording rec = ReadCsv(Csv("t_s,temp_C", t, v), "burst.csv", o);
  EXPECT_EQ(rec.rate_hz, 100);
  EXPECT_EQ(rec.columns[0].unit, "°C");
  ASSERT_EQ(rec.frames, 977u);  // 0 .. 9.755 s at 10 ms
  const std::vector<double>& x = rec.columns[0].values;
  EXPECT_EQ(x[0], 0);  // cell 0 holds the burst's three samples
  for (int c = 1; c < 5; ++c) EXPECT_TRUE(std::isnan(x[size_t(c)])) << c;  // 40 ms: a gap
  EXPECT_EQ(x[5], 1);
  o.max_gap_s = 0.04;  // now the 4 empty cells are bridged linearly
  Recording bridged = ReadCsv(Csv("t_s,temp_C", t, v), "burst.csv", o);
  EXPECT_NEAR(bridged.columns[0].values[2], 0.4, 1e-12);
  ASSERT_TRUE(bridged.timing && bridged.timing->resampled_hz);
  EXPECT_FALSE(bridged.timing->method.empty());
}

// A TRC of one marker at DataRate 100 with the given times; value = row number (an empty time
// list leaves the Time fields empty).
std::string Trc(const std::vector<double>& t, size_t rows) {
  std::string s =
      "PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "100\t100\t" +
      std::to_string(rows) + "\t1\tmm\nFrame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n";
  char buf[128];
  for (size_t i = 0; i < rows; ++i) {
    std::snprintf(buf, sizeof buf, "%zu\t%s\t%zu\t1\t2\n", i + 1,
                  t.empty() ? "" : std::to_string(t[i]).c_str(), i);
    s += buf;
  }
  return s;
}

TEST(TimeColumn, TrcTimesAreCheckedLikeCsvOnes) {
  // Regular: the file's rate, the interval statistics in `timing`.
  std::vector<double> t;
  for (int i = 0; i < 50; ++i) t.push_back(1 + i * 0.01);
  Recording rec = ReadTrc(Trc(t, t.size()), "t.trc");
  EXPECT_EQ(rec.rate_hz, 100);
  EXPECT_EQ(rec.frames, 50u);
  ASSERT_TRUE(rec.timing);
  EXPECT_EQ(rec.timing->column, "Time");
  EXPECT_NEAR(rec.timing->median_interval_s, 0.01, 1e-9);
  EXPECT_EQ(rec.timing->missing_samples, 0);
  // Two missing frames (a 30 ms step): gaps on the grid.
  std::vector<double> missing = t;
  missing.erase(missing.begin() + 10, missing.begin() + 12);
  rec = ReadTrc(Trc(missing, missing.size()), "t.trc");
  EXPECT_EQ(rec.frames, 50u);
  EXPECT_EQ(rec.timing->missing_samples, 2);
  EXPECT_FALSE(rec.markers[0].valid(10));
  EXPECT_FALSE(rec.markers[0].valid(11));
  EXPECT_EQ(rec.markers[0].x[12], 10);  // row 10 sits at its own time
  // Regular, but at 50 Hz against a DataRate of 100: read at the DataRate, with a warning.
  std::vector<double> slow;
  for (int i = 0; i < 50; ++i) slow.push_back(i * 0.02);
  rec = ReadTrc(Trc(slow, slow.size()), "t.trc");
  EXPECT_EQ(rec.rate_hz, 100);
  ASSERT_FALSE(rec.warnings.empty());
  EXPECT_NE(rec.warnings.back().find("spaced at 50 Hz"), std::string::npos) << rec.warnings.back();
  // Irregular (bursts of 2 ms in a 49 ms period): refused with the statistics...
  std::vector<double> burst;
  for (int b = 0; b < 40; ++b) {
    for (int k = 0; k < 3; ++k) burst.push_back(0.049 * b + 0.002 * k);
  }
  try {
    ReadTrc(Trc(burst, burst.size()), "burst.trc");
    FAIL() << "irregular TRC times were accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("burst.trc"), std::string::npos) << what;
    EXPECT_NE(what.find("column 'Time'"), std::string::npos) << what;
    EXPECT_NE(what.find("median 2 ms"), std::string::npos) << what;
    EXPECT_NE(what.find("max 45 ms"), std::string::npos) << what;
    EXPECT_NE(what.find("--resample"), std::string::npos) << what;
  }
  // ... or resampled onto a grid with --resample.
  ReadOptions o;
  o.resample_hz = 100;
  o.max_gap_s = 0.03;
  rec = ReadTrc(Trc(burst, burst.size()), "burst.trc", o);
  EXPECT_EQ(rec.rate_hz, 100);
  ASSERT_EQ(rec.frames, 193u);  // 0 .. 1.915 s at 10 ms
  ASSERT_EQ(rec.markers[0].x.size(), 193u);
  EXPECT_EQ(rec.markers[0].x[0], 1);  // the mean of rows 0, 1, 2
  EXPECT_TRUE(rec.markers[0].valid(0));
  EXPECT_FALSE(rec.markers[0].valid(2));  // 20-40 ms: no sample, longer than --max-gap
  EXPECT_TRUE(std::isnan(rec.markers[0].y[2]));
  EXPECT_EQ(rec.markers[0].x[5], 4);  // 49-53 ms: rows 3, 4, 5
  ASSERT_TRUE(rec.timing && rec.timing->resampled_hz);
  EXPECT_EQ(rec.resolution, 1);  // the rows' step before resampling
  // --rate overrides the file: the times are not used (as for CSV).
  o = ReadOptions{};
  o.rate_hz = 100;
  rec = ReadTrc(Trc(burst, burst.size()), "burst.trc", o);
  EXPECT_EQ(rec.frames, burst.size());
  // A regular jump of 10^4 frames puts more grid points than max_frames: refused, not
  // allocated.
  std::vector<double> jump = t;
  jump.back() += 100;
  o = ReadOptions{};
  o.max_frames = 5000;
  EXPECT_THROW(ReadTrc(Trc(jump, jump.size()), "t.trc", o), InputError);
  // No times at all: nothing to check; a time on some rows only, or not a number: refused.
  EXPECT_EQ(ReadTrc(Trc({}, 20), "t.trc").frames, 20u);
  std::string partial = Trc(t, t.size());
  partial += "51\t\t50\t1\t2\n";
  EXPECT_THROW(ReadTrc(partial, "t.trc"), InputError);
  std::string text = Trc(t, t.size());
  text += "51\tsoon\t50\t1\t2\n";
  EXPECT_THROW(ReadTrc(text, "t.trc"), InputError);
}

Recording Still(size_t frames, double rate_hz, double noise_mm, uint32_t seed) {
  Recording rec;
  rec.path = "synthetic";
  rec.format = RecordingFormat::kC3d;
  rec.rate_hz = rate_hz;
  rec.frames = frames;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise_mm);
  for (const char* label : {"A", "B"}) {
    MarkerTrack m;
    m.label = label;
    for (size_t f = 0; f < frames; ++f) {
      m.x.push_back(100 + n(rng));
      m.y.push_back(200 + n(rng));
      m.z.push_back(300 + n(rng));
      m.flags.push_back(kSampleValid);
    }
    rec.markers.push_back(std::move(m));
  }
  return rec;
}

TEST(StaticCheck, NoiseAndSpikesAreStaticMotionIsNot) {
  Recording rec = Still(12000, 120, 0.5, 1);  // 0.5 mm noise: worse than any mocap system
  rec.markers[1].x[6000] += 100;              // a one-frame spike (a marker swap)
  StaticCheck c = CheckStatic(rec, {});
  EXPECT_EQ(c.verdict, StaticVerdict::kStatic);
  EXPECT_LT(c.max_displacement_mm, 1.0);
  ASSERT_EQ(c.markers.size(), 2u);
  // B drifts 8 mm along z over the 100 s: 0.08 mm/s.
  for (size_t f = 0; f < rec.frames; ++f) rec.markers[1].z[f] += 8.0 * double(f) / 12000.0;
  c = CheckStatic(rec, {});
  EXPECT_EQ(c.verdict, StaticVerdict::kNotStatic);
  EXPECT_EQ(c.worst_marker, "B");
  // Block medians of 12 samples keep ~0.18 mm of the 0.5 mm noise per axis: the two end blocks
  // add up to ~0.6 mm, the largest of 1000 blocks' distances up to ~0.8 mm.
  EXPECT_NEAR(c.markers[1].displacement_mm, 8.0, 0.6);
  EXPECT_NEAR(c.markers[1].drift_mm_per_s, 0.08, 0.003);
  EXPECT_GT(c.markers[1].excursion_mm, 4.0);
  EXPECT_LT(c.markers[1].excursion_mm, 4.8);
  // The same in metres.
  rec.unit = "m";
  for (MarkerTrack& m : rec.markers) {
    for (double& z : m.z) z /= 1000;
    for (double& x : m.x) x /= 1000;
    for (double& y : m.y) y /= 1000;
  }
  const double before = c.markers[1].displacement_mm;
  c = CheckStatic(rec, {});
  EXPECT_NEAR(c.markers[1].displacement_mm, before, 1e-9 * before);
  rec.unit = "deg";
  EXPECT_EQ(CheckStatic(rec, {}).verdict, StaticVerdict::kNotChecked);
}

TEST(ChannelOutcome, ADeadChannelIsReportedAndTheRestAnalysed) {
  Recording rec = Still(4000, 100, 0.02, 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  MarkerTrack& b = rec.markers[1];
  for (size_t f = 0; f < rec.frames; ++f) {
    b.x[f] = b.y[f] = b.z[f] = nan;
    b.flags[f] = 0;
  }
  for (size_t f = 0; f < 2; ++f) {  // two valid frames: too few
    b.x[f] = b.y[f] = b.z[f] = 1;
    b.flags[f] = kSampleValid;
  }
  AnalysisSpec spec;
  spec.channels = {"A.x", "B.x"};
  spec.fit = FitOptions{};
  spec.fit->bootstrap = 0;
  ProgressSink sink;
  AnalysisResult r = Analyze(rec, spec, sink);
  ASSERT_EQ(r.channels.size(), 2u);
  EXPECT_EQ(r.channels[0].status, ChannelStatus::kOk);
  EXPECT_TRUE(r.channels[0].fit.has_value());
  EXPECT_EQ(r.channels[1].status, ChannelStatus::kTooFewSamples);
  EXPECT_NE(r.channels[1].reason.find("2 valid samples"), std::string::npos);
  EXPECT_TRUE(r.channels[1].curves.empty());
  bool warned = false;
  for (const std::string& w : r.warnings) warned |= w.find("B.x too_few_samples") == 0;
  EXPECT_TRUE(warned);
  // White noise fitted by the noise model: the model describes the curve.
  ASSERT_TRUE(r.channels[0].goodness_of_fit);
  EXPECT_TRUE(r.channels[0].goodness_of_fit->describes_curve)
      << r.channels[0].goodness_of_fit->p_value;
  // A short channel keeps its curves and says why there is no fit.
  spec.channels = {"A.x"};
  rec.frames = 200;
  for (MarkerTrack& m : rec.markers) {
    m.x.resize(200);
    m.y.resize(200);
    m.z.resize(200);
    m.flags.resize(200);
  }
  r = Analyze(rec, spec, sink);
  EXPECT_EQ(r.channels[0].status, ChannelStatus::kTooShortToFit);
  EXPECT_FALSE(r.channels[0].curves.empty());
  EXPECT_NE(r.channels[0].reason.find("256 valid samples"), std::string::npos);
  // Enough valid samples but scattered gaps: the reason is the gaps, with the longest run.
  {
    Recording gappy = rec;
    gappy.frames = 6000;
    // Every track as long as the recording (Recording's invariant; the pair statistics read
    // the other markers too): those not analysed here occluded throughout.
    for (MarkerTrack& m : gappy.markers) {
      m.x.resize(6000, NAN);
      m.y.resize(6000, NAN);
      m.z.resize(6000, NAN);
      m.flags.resize(6000, 0);
    }
    std::mt19937_64 rng(5);
    std::normal_distribution<double> normal(0.0, 0.01);
    MarkerTrack& a = gappy.markers[0];
    a.x.resize(6000);
    a.y.resize(6000);
    a.z.resize(6000);
    a.flags.assign(6000, kSampleValid);
    for (size_t k = 0; k < 6000; ++k) {
      a.x[k] = normal(rng);
      a.y[k] = normal(rng);
      a.z[k] = normal(rng);
      if (k % 10 == 9) {  // every tenth frame occluded: runs of 9 samples
        a.x[k] = a.y[k] = a.z[k] = NAN;
        a.flags[k] = 0;
      }
    }
    r = Analyze(gappy, spec, sink);
    ASSERT_EQ(r.channels[0].status, ChannelStatus::kTooShortToFit) << r.channels[0].reason;
    EXPECT_NE(r.channels[0].reason.find("gaps leave"), std::string::npos) << r.channels[0].reason;
    EXPECT_NE(r.channels[0].reason.find("5400 of 6000 samples are valid"), std::string::npos)
        << r.channels[0].reason;
    EXPECT_NE(r.channels[0].reason.find("longest gap-free run is 9 samples"), std::string::npos)
        << r.channels[0].reason;
  }
  // No usable channel at all is an error naming the reasons.
  spec.channels = {"B.x"};
  EXPECT_THROW(Analyze(rec, spec, sink), InputError);
}

TEST(HampelFloor, ComesFromTheResolution) {
  const std::vector<double> q = {1.0 / 131, 3.0 / 131, 3.0 / 131, 2.0 / 131, 0.0};
  EXPECT_NEAR(SmallestStep(q) * 131, 1.0, 1e-12);
  EXPECT_EQ(SmallestStep(std::vector<double>{2, 2, 2}), 0);
}

}  // namespace
}  // namespace mocapnoise
