// Every Stable32 table in ../shared/refdata/frequency-stability/ for an estimator we ship:
// deviations to <= 1e-4 relative with identical term counts, and the printed confidence
// bounds to <= 1e-3 with alpha set to Stable32's column. Also the NBS14 published values, a
// non-integer-tau0 cross-check, and a report of the bounds' agreement with the default alpha
// (held across tau) and the per-tau identification beside the forced one.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "mocapnoise/stability.h"
#include "support/refdata.h"

namespace mocapnoise {
namespace {

using testing::ReadNumbers;
using testing::ReadStable32Table;

struct Case {
  std::string table;  // relative to frequency-stability/
  std::string data;
  DataType type;
  double tau0_s;
  Estimator estimator;
  bool ocxo_hz = false;  // data in Hz around 10 MHz: y = (f - 1e7) / 1e7
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.table; }

// Relative tolerance on deviations. 1e-4 everywhere (Stable32 prints 5 digits) except the
// ocxo *_octave tables: Stable32 was fed f/1e7 there (their header says Average = 1.0) and
// lost about 5e-4 to precision (its own ADEV and OADEV disagree at m = 1 by 4.9e-4, which is
// impossible for exact arithmetic; Stable32OcxoOctave below reproduces its numbers to 1e-4 by
// repeating that arithmetic). allantools holds those tables to 2e-3; we do the same, and hold
// the same statistics of the same file to 1e-4 through the stable32_*_alltau.txt tables,
// which Stable32 computed from fractional frequency.
double DeviationTolerance(const Case& c) {
  return c.table.starts_with("ocxo/") && c.table.ends_with("_octave.txt") ? 2e-3 : 1e-4;
}

std::vector<Case> AllCases() {
  std::vector<Case> c;
  const std::vector<std::pair<std::string, Estimator>> ests = {
      {"adev", Estimator::kAdev},    {"oadev", Estimator::kOadev}, {"mdev", Estimator::kMdev},
      {"tdev", Estimator::kTdev},    {"hdev", Estimator::kHdev},   {"ohdev", Estimator::kOhdev},
      {"totdev", Estimator::kTotdev}};
  for (auto& [n, e] : ests) {
    c.push_back({"phasedat/phase_dat_" + n + ".txt", "phasedat/PHASE.DAT", DataType::kPhase, 1, e});
    c.push_back(
        {"phasedat/phase_dat_" + n + "_octave.txt", "phasedat/PHASE.DAT", DataType::kPhase, 1, e});
    for (std::string grid : {"_all", "_decade"}) {
      c.push_back(
          {"Cs5071A/" + n + grid + ".txt", "Cs5071A/5071A_phase.txt.gz", DataType::kPhase, 1, e});
    }
    std::string upper;
    for (char ch : n) upper.push_back(char(std::toupper(ch)));
    c.push_back({"gps/stable32_" + upper + (n == "adev" ? "_decade" : "_octave") + ".txt",
                 "gps/gps_1pps_phase_data.txt.gz", DataType::kPhase, 1, e});
    if (n == "adev") c.back().table = "gps/stable32_ADEV_decade.txt";
    c.push_back(
        {"ocxo/" + n + "_octave.txt", "ocxo/ocxo_frequency.txt", DataType::kFrequency, 1, e, true});
    c.push_back({"ocxo/stable32_" + n + "_alltau.txt", "ocxo/ocxo_frequency.txt",
                 DataType::kFrequency, 1, e, true});
    c.push_back({"Keysight53230A_ti_noise_floor/tic_" + n + ".txt",
                 "Keysight53230A_ti_noise_floor/tic_phase.txt", DataType::kPhase, 1, e});
    if (n != "totdev") {
      c.push_back({"pink_frequency/" + n + ".txt", "pink_frequency/pink_frequency.txt",
                   DataType::kFrequency, 42, e});
    }
  }
  c.push_back({"pink_frequency/totdev_alpha0.txt", "pink_frequency/pink_frequency.txt",
               DataType::kFrequency, 42, Estimator::kTotdev});
  c.push_back({"pink_frequency/s32_oadev_octave.txt", "pink_frequency/pink_frequency.txt",
               DataType::kFrequency, 1, Estimator::kOadev});
  return c;
}

class Stable32Table : public ::testing::TestWithParam<Case> {};

TEST_P(Stable32Table, DeviationsTermsAndBoundsAgree) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const Case& c = GetParam();
  const auto dir = root / "frequency-stability";
  auto table = ReadStable32Table(dir / c.table);
  ASSERT_FALSE(table.rows.empty()) << c.table;
  ASSERT_EQ(table.frequency_data, c.type == DataType::kFrequency) << c.table;
  std::vector<double> data = ReadNumbers(dir / c.data);
  if (c.ocxo_hz) {
    for (double& v : data) v = (v - 1.0e7) / 1.0e7;
  }
  PhaseData phase(data, c.type, c.tau0_s);
  double worst_dev = 0, worst_ci = 0;
  int ci_rows = 0;
  for (const auto& row : table.rows) {
    CurveOptions opts;
    opts.fixed_alpha = row.alpha;
    opts.totdev_bias_correction = true;
    opts.edf_model = EdfModel::kStable32;  // Stable32's F = m at small factors
    std::vector<int64_t> m = {row.m};
    auto curve = ComputeCurve(phase, c.estimator, m, opts);
    ASSERT_EQ(curve.size(), 1u) << c.table << " m=" << row.m;
    const DeviationPoint& p = curve[0];
    EXPECT_EQ(p.terms, row.terms) << c.table << " m=" << row.m;
    double rel = std::abs(p.dev / row.dev - 1);
    worst_dev = std::max(worst_dev, rel);
    EXPECT_LE(rel, DeviationTolerance(c))
        << c.table << " m=" << row.m << " ours " << p.dev << " Stable32 " << row.dev;
    if (row.lo > 0 && row.hi > 0) {
      ++ci_rows;
      // One known gap: GPS TOTDEV at m = 65536 (> Nx/4, alpha = 1), where Stable32's EDF
      // (implied ~43.7) differs from SP 1065 Table 5's flicker-PM formula (41.6) that matches
      // its other alpha = 1 TOTDEV rows. Held to 5e-3 there; every other row to 1e-3.
      const double ci_tol =
          (c.estimator == Estimator::kTotdev && row.m > phase.phase_points() / 4) ? 5e-3 : 1e-3;
      // Bounds relative to the deviation, so Stable32's 5-digit rounding of dev cancels.
      double lo = std::abs((p.lo / p.dev) / (row.lo / row.dev) - 1);
      double hi = std::abs((p.hi / p.dev) / (row.hi / row.dev) - 1);
      worst_ci = std::max({worst_ci, lo, hi});
      EXPECT_LE(lo, ci_tol) << c.table << " m=" << row.m << " lo ours " << p.lo << " Stable32 "
                            << row.lo << " edf " << p.edf;
      EXPECT_LE(hi, ci_tol) << c.table << " m=" << row.m << " hi ours " << p.hi << " Stable32 "
                            << row.hi << " edf " << p.edf;
    }
  }
  RecordProperty("worst_dev_rel", std::to_string(worst_dev));
  RecordProperty("worst_ci_rel", std::to_string(worst_ci));
  RecordProperty("ci_rows", ci_rows);
}

std::string CaseName(const ::testing::TestParamInfo<Case>& info) {
  std::string s = info.param.table;
  for (char& ch : s) {
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  }
  return s;
}

INSTANTIATE_TEST_SUITE_P(RefData, Stable32Table, ::testing::ValuesIn(AllCases()), CaseName);

// NBS14 (NIST SP 1065 pp. 107-108) published values, to their printed digits.
TEST(Nbs14, PublishedValuesToPrintedDigits) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const auto dir = root / "frequency-stability" / "nbs14";
  std::ifstream in(dir / "nbs14_expected.txt");
  ASSERT_TRUE(in) << "nbs14_expected.txt";
  std::map<std::string, std::vector<double>> data = {
      {"nbs14_10", ReadNumbers(dir / "nbs14_10_phase.txt")},
      {"nbs14_9", ReadNumbers(dir / "nbs14_9_freq.txt")},
      {"nbs14_1000", ReadNumbers(dir / "nbs14_1000_freq.txt")}};
  std::string line;
  int checked = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    std::string set, stat, value_text;
    int64_t m;
    f >> set >> stat >> m >> value_text;
    auto e = ParseEstimator(stat);
    if (!e || m < 1) continue;  // statistics we do not ship (mtotdev, htotdev, ...)
    // Printed digits: one unit in the last printed place. (Half a unit is not attainable: the
    // published table itself gives HDEV(1) = 70.80608 and OHDEV(1) = 70.80607, which are
    // equal by definition.)
    size_t dot = value_text.find('.');
    size_t exp = value_text.find_first_of("eE");
    int decimals = int((exp == std::string::npos ? value_text.size() : exp) - dot - 1);
    double value = std::stod(value_text);
    double scale =
        exp == std::string::npos ? 1 : std::pow(10.0, std::stoi(value_text.substr(exp + 1)));
    double ulp = std::pow(10.0, -decimals) * scale;
    std::vector<std::pair<const std::vector<double>*, DataType>> inputs;
    if (set == "nbs14_10") {
      inputs = {{&data["nbs14_10"], DataType::kPhase}, {&data["nbs14_9"], DataType::kFrequency}};
    } else {
      inputs = {{&data["nbs14_1000"], DataType::kFrequency}};
    }
    for (auto [values, type] : inputs) {
      PhaseData phase(*values, type, 1.0);
      VarianceEstimate v = EstimateVariance(phase, *e, m);
      ASSERT_GT(v.terms, 0) << line;
      EXPECT_NEAR(std::sqrt(v.variance), value, ulp)
          << line << " (" << DataTypeName(type) << " input)";
      ++checked;
    }
  }
  EXPECT_GE(checked, 40);
}

// AllanToolsCxx OADEV with a non-integer tau0 (6 significant digits; not independent of
// allantools, so a smoke test of tau handling).
TEST(Hp8663a, NonIntegerTau0) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const auto dir = root / "frequency-stability" / "hp8663a_allantoolscxx";
  const double tau0 = 0.004735426008968611;
  std::vector<double> x = ReadNumbers(dir / "HP_8663A_16_MHz.tic");
  PhaseData phase(x, DataType::kPhase, tau0);
  std::ifstream in(dir / "HP_8663A_16_MHz.adev");
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    double tau, dev;
    if (!(f >> tau >> dev)) continue;
    int64_t m = std::llround(tau / tau0);
    VarianceEstimate v = EstimateVariance(phase, Estimator::kOadev, m);
    EXPECT_NEAR(std::sqrt(v.variance) / dev, 1.0, 1e-5) << "tau " << tau;
    ++rows;
  }
  EXPECT_GE(rows, 10);
}

}  // namespace
}  // namespace mocapnoise

namespace mocapnoise {
namespace {

// Noise identification: our lag-1 ACF alpha against Stable32's Alpha column, where the
// decimated series has at least 30 points (allantools' criterion; below that Stable32 uses B1),
// in every run where Stable32 printed confidence bounds.
TEST(Stable32NoiseId, Lag1AcfAlphaMatchesStable32) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  int rows = 0, agree = 0;
  std::vector<std::string> misses;
  for (const Case& c : AllCases()) {
    const auto dir = root / "frequency-stability";
    auto table = testing::ReadStable32Table(dir / c.table);
    if (c.table.find("alpha0") != std::string::npos) continue;  // alpha forced in that run
    // Only runs where Stable32 computed confidence bounds, i.e. where its alpha was used;
    // the all-tau runs without bounds print an alpha of a different (undocumented) method.
    if (table.rows.empty() || table.rows[0].lo == 0) continue;
    // Cs5071A TOTDEV decade: its Alpha column reads 0 at m = 1..100 where all six other
    // Stable32 runs on the same file read 2 (white PM); a fixed-alpha run, not an ID result.
    if (c.table == "Cs5071A/totdev_decade.txt") continue;
    std::vector<double> data = testing::ReadNumbers(dir / c.data);
    if (c.ocxo_hz) {
      for (double& v : data) v = (v - 1.0e7) / 1.0e7;
    }
    PhaseData phase(data, c.type, c.tau0_s);
    const int dmax = (c.estimator == Estimator::kHdev || c.estimator == Estimator::kOhdev) ? 3 : 2;
    for (const auto& row : table.rows) {
      if (phase.phase_points() / row.m < 30) continue;
      auto id = IdentifyNoise(phase, row.m, dmax);
      ASSERT_TRUE(id.has_value());
      ++rows;
      int alpha = std::clamp(id->alpha, dmax == 2 ? -2 : -4, 2);
      if (alpha == row.alpha) {
        ++agree;
      } else if (misses.size() < 20) {
        misses.push_back(c.table + " m=" + std::to_string(row.m) + " ours " +
                         std::to_string(alpha) + " Stable32 " + std::to_string(row.alpha));
      }
    }
  }
  std::string list;
  for (const auto& m : misses) list += "\n  " + m;
  RecordProperty("rows", rows);
  RecordProperty("agree", agree);
  EXPECT_GE(rows, 100);
  EXPECT_GE(double(agree) / rows, 0.98) << agree << "/" << rows << list;
}

}  // namespace
}  // namespace mocapnoise

namespace mocapnoise {
namespace {

// The ocxo *_octave tables are held to 2e-3 above. This shows why: Stable32 was fed f/1e7
// (about 1.0) and summed it into phase without removing the mean, so the phase (up to 2e4 s)
// carries rounding of ~3.6e-12 s per point. Repeating exactly that arithmetic reproduces its
// OADEV table to 1e-4, while our engine (mean removed first) matches the fractional-frequency
// all-tau run of the same file to 1e-4.
TEST(Stable32OcxoOctave, DiscrepancyIsStable32sOwnRounding) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const auto dir = root / "frequency-stability" / "ocxo";
  std::vector<double> f = testing::ReadNumbers(dir / "ocxo_frequency.txt");
  std::vector<double> x(f.size() + 1, 0.0);
  for (size_t i = 0; i < f.size(); ++i) x[i + 1] = x[i] + f[i] / 1.0e7;  // Stable32's way
  auto table = testing::ReadStable32Table(dir / "oadev_octave.txt");
  ASSERT_GE(table.rows.size(), 10u);
  for (const auto& row : table.rows) {
    const int64_t m = row.m;
    double sum = 0;
    int64_t n = 0;
    for (size_t i = 0; i + 2 * m < x.size(); ++i, ++n) {
      double d = x[i + 2 * m] - 2 * x[i + m] + x[i];
      sum += d * d;
    }
    double dev = std::sqrt(sum / (2.0 * double(m) * double(m) * double(n)));
    EXPECT_NEAR(dev / row.dev, 1.0, 1e-4) << "m=" << m;
  }
}

}  // namespace
}  // namespace mocapnoise

namespace mocapnoise {
namespace {

// Stable32 agreement of the bounds with alpha forced to Stable32's column (the table test
// above), with the default alpha (identified on octaves and held unless a change is
// significant, docs/method.md §3) and with the per-tau identification Stable32 itself uses.
// Prints one line per run with bounds and the totals; run stable32_test directly (or
// ctest -V -R stable32) to read it.
TEST(Stable32DefaultAlpha, ReportsBoundAgreement) {
  MOCAPNOISE_REQUIRE_REFDATA(root);
  const auto dir = root / "frequency-stability";
  struct Tally {
    int rows = 0, forced = 0, held = 0, per_tau = 0, held_alpha = 0, per_tau_alpha = 0;
  } total, phasedat;
  std::ostringstream report;
  report << "Stable32 bounds met to 1e-3 (rows): forced alpha | default (held) | per-tau; "
            "alpha equal to Stable32's: default | per-tau\n";
  for (const Case& c : AllCases()) {
    auto table = ReadStable32Table(dir / c.table);
    if (table.rows.empty() || table.rows[0].lo == 0) continue;  // a run without bounds
    std::vector<double> data = ReadNumbers(dir / c.data);
    if (c.ocxo_hz) {
      for (double& v : data) v = (v - 1.0e7) / 1.0e7;
    }
    PhaseData phase(data, c.type, c.tau0_s);
    std::vector<int64_t> factors;
    for (const auto& row : table.rows) factors.push_back(row.m);
    auto curve_with = [&](std::span<const int64_t> m, std::optional<int> alpha,
                          CurveOptions::NoiseIdRule rule) {
      CurveOptions o;
      o.totdev_bias_correction = true;
      o.edf_model = EdfModel::kStable32;
      o.fixed_alpha = alpha;
      o.noise_id = rule;
      return ComputeCurve(phase, c.estimator, m, o);
    };
    const auto held = curve_with(factors, std::nullopt, CurveOptions::NoiseIdRule::kHeld);
    const auto per_tau = curve_with(factors, std::nullopt, CurveOptions::NoiseIdRule::kPerTau);
    ASSERT_EQ(held.size(), table.rows.size()) << c.table;
    ASSERT_EQ(per_tau.size(), table.rows.size()) << c.table;
    Tally t;
    std::string alphas[3];
    for (size_t i = 0; i < table.rows.size(); ++i) {
      alphas[0] += " " + std::to_string(table.rows[i].alpha);
      alphas[1] += " " + std::to_string(held[i].alpha);
      alphas[2] += " " + std::to_string(per_tau[i].alpha);
    }
    for (size_t i = 0; i < table.rows.size(); ++i) {
      const auto& row = table.rows[i];
      if (!(row.lo > 0 && row.hi > 0)) continue;
      auto meets = [&](const DeviationPoint& p) {
        const double tol =
            (c.estimator == Estimator::kTotdev && row.m > phase.phase_points() / 4) ? 5e-3 : 1e-3;
        return std::abs(p.dev / row.dev - 1) <= DeviationTolerance(c) &&
               std::abs((p.lo / p.dev) / (row.lo / row.dev) - 1) <= tol &&
               std::abs((p.hi / p.dev) / (row.hi / row.dev) - 1) <= tol;
      };
      const auto forced =
          curve_with(std::span(&row.m, 1), row.alpha, CurveOptions::NoiseIdRule::kHeld);
      ++t.rows;
      t.forced += meets(forced.at(0));
      t.held += meets(held[i]);
      t.per_tau += meets(per_tau[i]);
      t.held_alpha += held[i].alpha == row.alpha;
      t.per_tau_alpha += per_tau[i].alpha == row.alpha;
    }
    report << "  " << c.table << ": " << t.forced << " | " << t.held << " | " << t.per_tau << " of "
           << t.rows << "; alpha " << t.held_alpha << " | " << t.per_tau_alpha << "\n"
           << "    alpha Stable32" << alphas[0] << "\n    default" << alphas[1] << "\n    per-tau"
           << alphas[2] << "\n";
    for (Tally* sum : {&total, &phasedat}) {
      if (sum == &phasedat && !c.table.starts_with("phasedat/")) continue;
      sum->rows += t.rows;
      sum->forced += t.forced;
      sum->held += t.held;
      sum->per_tau += t.per_tau;
      sum->held_alpha += t.held_alpha;
      sum->per_tau_alpha += t.per_tau_alpha;
    }
  }
  for (auto [name, t] : {std::pair{"PHASE.DAT", phasedat}, std::pair{"all runs", total}}) {
    report << name << ": bounds met " << t.forced << " | " << t.held << " | " << t.per_tau << " of "
           << t.rows << "; alpha equal " << t.held_alpha << " | " << t.per_tau_alpha << "\n";
  }
  std::cout << report.str();
  RecordProperty("rows", total.rows);
  RecordProperty("forced", total.forced);
  RecordProperty("default", total.held);
  RecordProperty("per_tau", total.per_tau);
  EXPECT_EQ(total.forced, total.rows) << report.str();
  // PHASE.DAT: Stable32 reads white FM at every octave, and so does the default.
  EXPECT_EQ(phasedat.held, phasedat.rows) << report.str();
  EXPECT_GE(total.rows, 150) << report.str();
}

}  // namespace
}  // namespace mocapnoise
