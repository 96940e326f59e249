// The plot's building blocks: tick and value text, units, page files, the confidence level read
// back from the bounds, the sinusoid envelope, the page layout and the removal of stale pages
// (client/plot/).

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mocapnoise/model.h"
#include "mocapnoise/stability.h"
#include "plot/plot.h"
#include "plot/plot_components.h"
#include "plot/plot_layout.h"
#include "plot/plot_level.h"
#include "plot/plot_map.h"
#include "plot/plot_sinusoid.h"
#include "plot/plot_text.h"
#include "plot/plot_units.h"

namespace mocapnoise::cli::plot {
namespace {

using nlohmann::json;

TEST(PlotText, OneTickStyleForEveryDecade) {
  EXPECT_EQ(DecadeLabel(-3), "10⁻³");
  EXPECT_EQ(DecadeLabel(0), "10⁰");
  EXPECT_EQ(DecadeLabel(1), "10¹");
  EXPECT_EQ(DecadeLabel(4), "10⁴");
  EXPECT_EQ(DecadeLabel(-12), "10⁻¹²");
}

TEST(PlotText, Values) {
  EXPECT_EQ(FormatValue(0.0201), "0.020");
  EXPECT_EQ(FormatValue(12.3), "12");
  EXPECT_EQ(FormatValue(5.26), "5.3");
  EXPECT_EQ(FormatValue(6.7e-6), "6.7×10⁻⁶");
  EXPECT_EQ(FormatValue(9.96), "10");
  EXPECT_EQ(FormatValue(14.4, 3), "14.4");
  EXPECT_EQ(FormatValue(12345.0), "1.2×10⁴");
  EXPECT_EQ(FormatValue(0.0), "0");
  EXPECT_EQ(TrimmedValue(12.0), "12");
  EXPECT_EQ(TrimmedValue(0.5), "0.5");
  EXPECT_EQ(TrimmedValue(2.50e-5), "2.5×10⁻⁵");
}

TEST(PlotText, UnitsAndNames) {
  EXPECT_EQ(WithTime("mm", 2, "·s"), "mm²·s");
  EXPECT_EQ(WithTime("mm", 1, "/√s"), "mm/√s");
  EXPECT_EQ(WithTime("°/s", 2, "/s"), "(°/s)²/s");
  EXPECT_EQ(WithTime("°", 2, ""), "°²");
  EXPECT_EQ(WithTime("", 2, "·s"), "s");
  EXPECT_EQ(FileName("/a/b/static.c3d"), "static.c3d");
  EXPECT_EQ(XmlEscaped("a<b & 'c'"), "a&lt;b &amp; &apos;c&apos;");
}

TEST(PlotUnits, FromTheChannelWithOneDefault) {
  EXPECT_EQ(ChannelUnit(json{{"unit", "deg"}}), "deg");
  EXPECT_EQ(ChannelUnit(json{{"unit", ""}}), "");
  EXPECT_EQ(ChannelUnit(json::object()), std::string(kDefaultUnit));
  EXPECT_EQ(DeviationUnit("mm", "freq", "oadev"), "mm");
  EXPECT_EQ(DeviationUnit("mm", "freq", "tdev"), "mm·s");
  EXPECT_EQ(DeviationUnit("s", "phase", "oadev"), "");
  EXPECT_EQ(DeviationUnit("mm", "phase", "tdev"), "mm");
}

TEST(PlotLayout, PageFiles) {
  EXPECT_EQ(PagePath("out/plot.svg", 1), "out/plot.svg");
  EXPECT_EQ(PagePath("out/plot.svg", 2), "out/plot-2.svg");
  EXPECT_EQ(PagePath("out.d/plot", 3), "out.d/plot-3");
  EXPECT_EQ(PagePath(".svg", 2), ".svg-2");
}

// The pages after the last one written go; files that only look alike stay.
TEST(PlotLayout, StalePagesOfALongerPlotAreRemoved) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("mocapnoise_pages_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<std::string> names = {
      "p.svg",   "p-2.svg", "p-3.svg",  "p-4.svg",     "p-11.svg", "p-02.svg", "p-x.svg",
      "p-3.png", "q-3.svg", "pp-3.svg", "p-3.svg.bak", "p",        "p-3"};
  for (const std::string& n : names) std::ofstream(dir / n) << "x";
  fs::create_directories(dir / "p-5.svg");  // a directory of that name is not a page file
  const std::vector<std::string> removed = RemoveStalePages((dir / "p.svg").string(), 2);
  EXPECT_EQ(removed,
            (std::vector<std::string>{(dir / "p-3.svg").string(), (dir / "p-4.svg").string(),
                                      (dir / "p-11.svg").string()}));
  for (const std::string& n : names) {
    const bool gone = n == "p-3.svg" || n == "p-4.svg" || n == "p-11.svg";
    EXPECT_EQ(fs::exists(dir / n), !gone) << n;
  }
  EXPECT_TRUE(fs::is_directory(dir / "p-5.svg"));
  // A path without an extension: its pages are p-K.
  EXPECT_EQ(RemoveStalePages((dir / "p").string(), 1),
            (std::vector<std::string>{(dir / "p-3").string()}));
  EXPECT_TRUE(fs::exists(dir / "p-2.svg"));
  // One page written: every further page goes.
  EXPECT_EQ(RemoveStalePages((dir / "p.svg").string(), 1),
            (std::vector<std::string>{(dir / "p-2.svg").string()}));
  fs::remove_all(dir);
}

json Channels(int n, const std::vector<std::string>& estimators) {
  json channels = json::array();
  for (int c = 0; c < n; ++c) {
    json curves = json::object();
    for (const auto& e : estimators) curves[e] = json::array({{{"tau_s", 1.0}, {"dev", 1.0}}});
    channels.push_back({{"name", "M" + std::to_string(c / 3) + ".x"}, {"curves", curves}});
  }
  channels.push_back({{"name", "dead"}, {"curves", json::object()}});
  return json{{"channels", channels}};
}

TEST(PlotLayout, TwentySixMarkersAreSevenPagesOfTwelve) {
  const Layout l = LayOut(Channels(78, {"oadev"}));
  EXPECT_EQ(l.columns, 3);
  ASSERT_EQ(l.pages.size(), 7u);
  for (size_t p = 0; p + 1 < l.pages.size(); ++p) EXPECT_EQ(l.pages[p].size(), 12u);
  EXPECT_EQ(l.pages.back().size(), 6u);
}

TEST(PlotLayout, OneColumnPerEstimatorInEnumOrder) {
  const Layout l = LayOut(Channels(5, {"tdev", "mdev", "oadev"}));
  EXPECT_EQ(l.columns, 3);
  ASSERT_EQ(l.pages.size(), 2u);  // 5 rows, 4 a page
  EXPECT_EQ(l.pages[0][0]->estimator, "oadev");
  EXPECT_EQ(l.pages[0][1]->estimator, "mdev");
  EXPECT_EQ(l.pages[0][2]->estimator, "tdev");
  // Five estimators wrap at kMaxColumns; each channel starts a new row.
  const Layout w = LayOut(Channels(1, {"adev", "oadev", "mdev", "tdev", "hdev"}));
  EXPECT_EQ(w.columns, kMaxColumns);
  ASSERT_EQ(w.pages[0].size(), 8u);
  EXPECT_FALSE(w.pages[0][5].has_value());
}

TEST(PlotLevel, ReadBackFromTheBounds) {
  for (double level : {0.683, 0.95, 0.9}) {
    json points = json::array();
    for (double edf : {3.5, 40.0, 900.0}) {
      const double dev = 0.01;
      const double p_lo = (1 - level) / 2;
      points.push_back({{"dev", dev},
                        {"edf", edf},
                        {"lo", dev * std::sqrt(edf / ChiSquareQuantile(1 - p_lo, edf))},
                        {"hi", dev * std::sqrt(edf / ChiSquareQuantile(p_lo, edf))}});
    }
    points.push_back({{"dev", 0.01}, {"edf", nullptr}, {"lo", nullptr}, {"hi", nullptr}});
    auto got = BoundsLevel(points);
    ASSERT_TRUE(got.has_value());
    EXPECT_NEAR(*got, level, 1e-4);
  }
  EXPECT_EQ(BoundsLegend(0.683), "68.3 % bounds");
  EXPECT_EQ(BoundsLegend(0.95), "95 % bounds");
  EXPECT_FALSE(BoundsLevel(json::array()).has_value());
  EXPECT_EQ(BoundsLegend(std::nullopt), "bounds (level not recorded)");
}

TEST(PlotSinusoid, EnvelopeTouchesTheLobesFromAbove) {
  const double a = 2e-3, f0 = 0.5, tau0 = 1.0 / 120;
  ModelGrid grid;
  grid.tau0_s = tau0;
  std::vector<double> tau;
  for (int m = 1; m <= 12000; ++m) tau.push_back(m * tau0);
  const std::vector<double> env = SinusoidEnvelope(a, f0, tau0, tau);
  double peak = 0;
  size_t at = 0;
  for (size_t i = 0; i < tau.size(); ++i) {
    const double dev = a * std::sqrt(SinusoidAvar(tau[i], f0, grid));
    EXPECT_GE(env[i], dev * (1 - 1e-12)) << tau[i];
    if (f0 * tau[i] <= 0.5) {
      EXPECT_NEAR(env[i], dev, 1e-15) << tau[i];
    }
    if (env[i] > peak) {
      peak = env[i];
      at = i;
    }
    // At the lobe tops f0 tau = n + 1/2 the envelope is the curve.
    const double n = f0 * tau[i] - 0.5;
    if (n > 0 && std::abs(n - std::round(n)) < 1e-9) {
      EXPECT_NEAR(env[i] / dev, 1, 1e-9);
    }
  }
  for (size_t i = at + 1; i < tau.size(); ++i) EXPECT_LE(env[i], env[i - 1]);
  EXPECT_NEAR(f0 * tau[at], 0.371, 0.005);  // the bump's maximum (docs/method.md §1.3)
}

TEST(PlotComponents, NamesAUserKnows) {
  const json fit = {{"h_0", 6.7e-6},
                    {"drift", 3e-4},
                    {"gauss_markov", {{{"qc", 0.01}, {"tc_s", 12.0}}}},
                    {"sinusoids", {{{"amplitude", 1.8e-3}, {"f0_hz", 0.5}}}}};
  const double tau0 = 1.0 / 120;
  EXPECT_EQ(DescribeComponent("white", fit, "mm", tau0).title, "white noise 0.020 mm per frame");
  EXPECT_EQ(DescribeComponent("white", fit, "mm", tau0).detail,
            "h₀ = 6.7×10⁻⁶ mm²·s; RMS at 120 Hz");
  EXPECT_EQ(DescribeComponent("gauss_markov_1", fit, "mm", tau0).title, "Gauss–Markov T_c = 12 s");
  EXPECT_EQ(DescribeComponent("gauss_markov_1", fit, "mm", tau0).detail,
            "σ = 0.024 mm, q_c = 0.010 mm/√s");
  EXPECT_EQ(DescribeComponent("sinusoid_1", fit, "mm", tau0).title, "sinusoid 0.5 Hz");
  EXPECT_EQ(DescribeComponent("drift", fit, "mm", tau0).title, "drift 3.0×10⁻⁴ mm/s");
  EXPECT_EQ(DescribeComponent("gauss_markov_2", fit, "mm", tau0).title, "Gauss–Markov");
}

// Issue 13, outside tester's finding 8: at 100 Hz tau0 is 10^-2, a whole decade, so the axis
// began at it and the baseline's band and the checked value's diamond there were half clipped
// by the panel's frame. Each mark now lies wholly inside the plot area, at 100 Hz and 120 Hz,
// and at a whole decade on the right (100 s) too.
TEST(PlotBaseline, TheBandAndDiamondAtTau0AreInsideThePanel) {
  for (const double rate_hz : {100.0, 120.0, 1000.0}) {
    const double tau0_s = 1 / rate_hz;
    json curve = json::array();
    for (double tau = tau0_s; tau <= 100.0 * 1.0001; tau *= 10) {
      curve.push_back({{"tau_s", tau}, {"dev", 0.02}, {"lo", 0.018}, {"hi", 0.022}});
    }
    curve.push_back({{"tau_s", 100.0}, {"dev", 0.02}, {"lo", 0.01}, {"hi", 0.04}});
    json values = json::array();
    for (const double tau : {tau0_s, 100.0}) {
      values.push_back({{"key", tau == 100.0 ? "x oadev@100s" : "x oadev@tau0"},
                        {"kind", "x"},
                        {"estimator", "oadev"},
                        {"verdict", "ok"},
                        {"tau_s", tau},
                        {"value_mm", 0.02},
                        {"baseline_geomean_mm", 0.02},
                        {"band_low_mm", 0.016},
                        {"band_high_mm", 0.025}});
    }
    const json analysis = {
        {"input", {{"rate_hz", rate_hz}}},
        {"channels",
         json::array({{{"name", "M1.x"}, {"unit", "mm"}, {"curves", {{"oadev", curve}}}}})},
        {"room_check",
         {{"verdict", "ok"}, {"baseline", "ref"}, {"alert_t", 5.0}, {"values", values}}}};
    const std::vector<std::string> pages = PlotPages(analysis, "p.svg");
    ASSERT_EQ(pages.size(), 1u);
    const std::string& svg = pages[0];
    auto number_after = [&](size_t from, const std::string& attr) {
      const size_t at = svg.find(attr + "='", from);
      EXPECT_NE(at, std::string::npos) << attr;
      return std::stod(svg.substr(at + attr.size() + 2));
    };
    const size_t clip = svg.find("<clipPath");
    ASSERT_NE(clip, std::string::npos);
    const double x0 = number_after(clip, "x"), x1 = x0 + number_after(clip, "width");
    int bands = 0, diamonds = 0;
    for (size_t at = svg.find("class='baseline-band'"); at != std::string::npos;
         at = svg.find("class='baseline-band'", at + 1), ++bands) {
      const double x = number_after(at, "x"), w = number_after(at, "width");
      EXPECT_GE(x, x0) << rate_hz << " Hz: a band starts left of the frame";
      EXPECT_LE(x + w, x1) << rate_hz << " Hz: a band ends right of the frame";
    }
    for (size_t at = svg.find("class='checked-value'"); at != std::string::npos;
         at = svg.find("class='checked-value'", at + 1), ++diamonds) {
      const double x = number_after(at, "data-x");
      EXPECT_GE(x - 5, x0) << rate_hz << " Hz: a diamond crosses the left edge";
      EXPECT_LE(x + 5, x1) << rate_hz << " Hz: a diamond crosses the right edge";
    }
    EXPECT_EQ(bands, 2);
    EXPECT_EQ(diamonds, 2);
  }
}

// An outside tester's find (issue 15): the plan view's "worst: place1.csv:D" ran past the
// view's right edge under the side view. Every worst label, wherever the worst place is
// (right edge, top, left, a long name), ends inside its own view (8 px a character, as drawn).
TEST(PlotMap, TheWorstLabelStaysInsideItsView) {
  constexpr double kLeft = 70, kTop = 60, kView = 420, kGap = 90;  // plot_map.cc
  const std::vector<std::array<double, 3>> spots = {
      {0, 0, 0}, {2000, 2000, 500}, {-130, 90, 40}, {1900, 150, -130}};
  for (size_t worst = 0; worst < spots.size(); ++worst) {
    for (const std::string name : {"place1.csv:D", "/a/long/directory/path/of/the/place.csv:D"}) {
      NoiseMap map;
      map.estimator = "oadev";
      map.taus_s = {0.01};
      for (size_t i = 0; i < spots.size(); ++i) {
        NoiseMapPlace p;
        p.label = i == worst ? name : "P" + std::to_string(i);
        p.mean_mm = spots[i];
        p.adev_mm = {i == worst ? 0.03 : 0.01 + 0.001 * double(i)};
        map.places.push_back(p);
      }
      map.adev = {NoiseMapSpread{0.01, 0.0115, 0.03, 3, worst, 0}};
      const std::string svg = plot::NoiseMapSvg(map, 0);
      int labels = 0;
      for (size_t at = 0; (at = svg.find(">worst: ", at)) != std::string::npos; ++at) {
        const size_t open = svg.rfind("<text x='", at);
        const double x = std::stod(svg.substr(open + 9));
        const double y = std::stod(svg.substr(svg.find("y='", open) + 3));
        const std::string text = svg.substr(at + 1, svg.find("</text>", at) - at - 1);
        size_t chars = 0;
        for (char c : text) chars += (c & 0xC0) != 0x80 ? 1 : 0;
        const double px = labels == 0 ? kLeft : kLeft + kView + kGap;
        EXPECT_GE(x, px) << text;
        EXPECT_LE(x + 8.0 * double(chars), px + kView) << text;
        EXPECT_GE(y - 13, kTop) << text;
        EXPECT_LE(y, kTop + kView) << text;
        EXPECT_NE(text.find(":D"), std::string::npos) << text;  // the marker's name is kept
        ++labels;
      }
      EXPECT_EQ(labels, 2) << name;
    }
  }
}

}  // namespace
}  // namespace mocapnoise::cli::plot
