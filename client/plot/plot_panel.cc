#include "plot/plot_panel.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <sstream>
#include <utility>
#include <vector>

#include "plot/plot_axes.h"
#include "plot/plot_components.h"
#include "plot/plot_legend.h"
#include "plot/plot_level.h"
#include "plot/plot_sinusoid.h"
#include "plot/plot_text.h"
#include "plot/plot_units.h"

namespace mocapnoise::cli::plot {

namespace {

using nlohmann::json;

struct Curve {
  std::vector<double> tau, dev, lo, hi;  // lo/hi 0 where the JSON has no bound
};

double Num(const json& p, const char* key) {
  const auto it = p.find(key);
  return it != p.end() && it->is_number() ? it->get<double>() : 0.0;
}

Curve ReadCurve(const json& points) {
  Curve c;
  for (const auto& p : points) {
    c.tau.push_back(Num(p, "tau_s"));
    c.dev.push_back(Num(p, "dev"));
    c.lo.push_back(Num(p, "lo"));
    c.hi.push_back(Num(p, "hi"));
  }
  return c;
}

// Legend order: the power laws by their slope (short-τ terms first), then the numbered terms.
int ComponentRank(const std::string& name) {
  static const char* const order[] = {"violet",      "blue",  "white",         "flicker",
                                      "random_walk", "drift", "gauss_markov_", "sinusoid_"};
  for (int i = 0; i < int(std::size(order)); ++i) {
    if (name.rfind(order[i], 0) == 0) return i;
  }
  return int(std::size(order));
}

struct Component {
  std::string name;
  std::vector<double> dev;
};

// The fit as drawn on this panel: only on the estimator it was fitted to.
struct FitView {
  const json* fit = nullptr;
  std::vector<double> tau;  // components' grid
  std::vector<Component> components;
  std::vector<double> total_tau, total_dev;
};

FitView ReadFit(const json& channel, const std::string& estimator, double tau0_s) {
  FitView v;
  const auto fit = channel.find("fit");
  if (fit == channel.end() || !fit->is_object()) return v;
  if (fit->value("estimator", std::string("oadev")) != estimator) return v;
  v.fit = &*fit;
  for (const auto& p : fit->value("model_curve", json::array())) {
    v.total_tau.push_back(Num(p, "tau_s"));
    v.total_dev.push_back(Num(p, "dev"));
  }
  const auto comps = fit->find("components");
  if (comps == fit->end() || !comps->is_object()) return v;
  v.tau = comps->value("tau_s", std::vector<double>{});
  const json devs = comps->value("dev", json::object());
  for (auto it = devs.begin(); it != devs.end(); ++it) {
    const std::string& name = it.key();
    Component c{name, it.value().get<std::vector<double>>()};
    const json& term = ComponentTerm(*fit, name);
    if (name.rfind("sinusoid_", 0) == 0 && term.is_object()) {
      c.dev = SinusoidEnvelope(Num(term, "amplitude"), Num(term, "f0_hz"), tau0_s, v.tau);
    }
    v.components.push_back(std::move(c));
  }
  std::stable_sort(v.components.begin(), v.components.end(),
                   [](const Component& a, const Component& b) {
                     return ComponentRank(a.name) < ComponentRank(b.name);
                   });
  return v;
}

std::string Points(const Axes& a, const std::vector<double>& x, const std::vector<double>& y) {
  std::ostringstream o;
  o.precision(6);
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (!(y[i] > 0) || !(x[i] > 0)) continue;
    o << a.X(x[i]) << "," << a.Y(y[i]) << " ";
  }
  return o.str();
}

// Dotted lines of slope −1, −½, 0, +½ through the curve's first point, labelled where they
// leave the plot area.
void DrawSlopes(std::ostream& svg, const Axes& a, const Curve& c) {
  size_t first = 0;
  while (first < c.dev.size() && !(c.dev[first] > 0 && c.tau[first] > 0)) ++first;
  if (first == c.dev.size()) return;
  static const std::pair<double, const char*> slopes[] = {
      {-1.0, "−1"}, {-0.5, "−½"}, {0.0, "0"}, {0.5, "+½"}};
  for (const auto& [s, label] : slopes) {
    double seg[4];
    if (!a.SlopeSegment(c.tau[first], c.dev[first], s, seg)) continue;
    svg << "<line class='slope' data-slope='" << s << "' x1='" << seg[0] << "' y1='" << seg[1]
        << "' x2='" << seg[2] << "' y2='" << seg[3]
        << "' stroke='#888' stroke-width='1' stroke-dasharray='1,3'/>"
        << "<text class='slope-label' x='" << seg[2] - 3 << "' y='" << seg[3] + (s > 0 ? 12 : -5)
        << "' font-size='10' fill='#777' text-anchor='end'>" << label << "</text>\n";
  }
}

void DrawMeasured(std::ostream& svg, const Axes& a, const Curve& c, const std::string& estimator,
                  const char* color) {
  std::ostringstream band;
  band.precision(6);
  for (size_t i = 0; i < c.tau.size(); ++i) {
    if (c.lo[i] > 0) band << a.X(c.tau[i]) << "," << a.Y(c.lo[i]) << " ";
  }
  for (size_t i = c.tau.size(); i-- > 0;) {
    if (c.hi[i] > 0) band << a.X(c.tau[i]) << "," << a.Y(c.hi[i]) << " ";
  }
  svg << "<polygon class='band' points='" << band.str() << "' fill='" << color
      << "' fill-opacity='0.25' stroke='none'/>\n";
  svg << "<polyline class='measured' data-estimator='" << XmlEscaped(estimator) << "' points='"
      << Points(a, c.tau, c.dev) << "' fill='none' stroke='" << color << "' stroke-width='1.5'/>\n";
  for (size_t i = 0; i < c.tau.size(); ++i) {
    if (c.dev[i] > 0) {
      svg << "<circle cx='" << a.X(c.tau[i]) << "' cy='" << a.Y(c.dev[i]) << "' r='2.5' fill='"
          << color << "'/>";
    }
  }
  svg << "\n";
}

// Components dashed, the total solid; their legend entries.
std::vector<LegendEntry> DrawFit(std::ostream& svg, const Axes& a, const FitView& f,
                                 const std::string& unit, double tau0_s) {
  std::vector<LegendEntry> legend;
  for (const Component& c : f.components) {
    const char* color = ComponentColor(c.name);
    svg << "<polyline class='component' data-component='" << XmlEscaped(c.name) << "' points='"
        << Points(a, f.tau, c.dev) << "' fill='none' stroke='" << color
        << "' stroke-width='1.3' stroke-dasharray='5,3'/>\n";
    const ComponentLabel label = DescribeComponent(c.name, *f.fit, unit, tau0_s);
    legend.push_back({LegendEntry::Kind::kComponent, color, label.title, label.detail});
  }
  if (!f.total_dev.empty()) {
    svg << "<polyline class='fit-total' points='" << Points(a, f.total_tau, f.total_dev)
        << "' fill='none' stroke='#cb181d' stroke-width='2'/>\n";
    legend.push_back({LegendEntry::Kind::kTotal, "#cb181d", "fitted total", ""});
  }
  return legend;
}

// "varpro fit, converged" (the components are in the legend above it).
std::string FitNote(const json* fit) {
  if (!fit) return "";
  const std::string s = fit->value("method", std::string()) + " fit";
  const std::string termination = fit->value("termination", std::string());
  return termination.empty() ? s : s + ", " + termination;
}

Axes PanelAxes(double px, double py, const Curve& c, const FitView& f,
               const std::vector<BaselineMark>& baseline) {
  std::vector<double> xs = c.tau, ys;
  for (const BaselineMark& m : baseline) {  // the whole band in view
    xs.push_back(m.tau_s);
    ys.push_back(m.low_mm);
    ys.push_back(m.high_mm);
  }
  for (size_t i = 0; i < c.dev.size(); ++i) {
    ys.push_back(c.lo[i] > 0 ? c.lo[i] : c.dev[i]);
    ys.push_back(c.hi[i] > 0 ? c.hi[i] : c.dev[i]);
  }
  double low = HUGE_VAL;
  for (double y : ys) {
    if (y > 0) low = std::min(low, y);
  }
  if (std::isfinite(low)) ys.push_back(low / 5);  // room for components below the curve
  ys.insert(ys.end(), f.total_dev.begin(), f.total_dev.end());
  Axes a = AxesCovering(px, py, xs, ys);
  // A mark is drawn kBaselineMarkHalfWidthPx either side of its tau: at a whole decade (tau0 of
  // 100 Hz is 10^-2) it would sit on the frame, half clipped, so the axis gets a decade more.
  for (const BaselineMark& m : baseline) {
    const Area p = a.PlotArea();
    if (a.X(m.tau_s) - kBaselineMarkHalfWidthPx < p.x0 + 1) a.lx0 -= 1;
    if (a.X(m.tau_s) + kBaselineMarkHalfWidthPx > p.x1 - 1) a.lx1 += 1;
  }
  return a;
}

}  // namespace

const char* EstimatorColor(const std::string& estimator) {
  static const std::pair<const char*, const char*> fixed[] = {
      {"oadev", "#08519c"}, {"adev", "#3182bd"},  {"mdev", "#6a51a3"},  {"tdev", "#006d2c"},
      {"hdev", "#a63603"},  {"ohdev", "#d94801"}, {"totdev", "#525252"}};
  for (const auto& [n, c] : fixed) {
    if (estimator == n) return c;
  }
  return "#08519c";
}

void DrawPanel(std::ostream& svg, const PanelSpec& spec, double px, double py) {
  const json& ch = *spec.channel;
  const Curve c = ReadCurve(ch.at("curves").at(spec.estimator));
  const std::string unit = ChannelUnit(ch);
  const std::string dev_unit =
      DeviationUnit(unit, ch.value("data_type", std::string("freq")), spec.estimator);
  const FitView f = ReadFit(ch, spec.estimator, spec.tau0_s);
  const Axes a = PanelAxes(px, py, c, f, spec.baseline);
  const std::string name = ch.value("name", std::string());
  const char* color = EstimatorColor(spec.estimator);
  svg << "<g class='panel' data-channel='" << XmlEscaped(name) << "' data-estimator='"
      << XmlEscaped(spec.estimator) << "'>\n";
  const std::string clip = "clip" + std::to_string(spec.id);
  DrawAxes(svg, a, clip, spec.estimator + (dev_unit.empty() ? "" : " (" + dev_unit + ")"));
  const Area p = a.PlotArea();
  svg << "<text class='title' x='" << p.x0 << "' y='" << p.y0 - 12
      << "' font-size='13' font-weight='bold'>"
      << XmlEscaped(name + (unit.empty() ? "" : " (" + unit + ")") + " — " + spec.estimator)
      << "</text>\n";
  svg << "<g clip-path='url(#" << clip << ")'>\n";
  DrawSlopes(svg, a, c);
  const std::vector<LegendEntry> baseline =
      spec.check ? DrawBaseline(svg, a, spec.baseline, *spec.check) : std::vector<LegendEntry>{};
  DrawMeasured(svg, a, c, spec.estimator, color);
  std::vector<LegendEntry> legend = {
      {LegendEntry::Kind::kMeasured, color, "measured " + spec.estimator, ""},
      {LegendEntry::Kind::kBand, color,
       BoundsLegend(BoundsLevel(ch.at("curves").at(spec.estimator))), "chi-square, EDF per τ"}};
  if (f.fit) {
    for (LegendEntry& e : DrawFit(svg, a, f, dev_unit, spec.tau0_s)) legend.push_back(e);
  }
  legend.insert(legend.end(), baseline.begin(), baseline.end());
  svg << "</g>\n";
  legend.push_back({LegendEntry::Kind::kSlopes, "#888", "slopes −1, −½, 0, +½", ""});
  DrawLegend(svg, a, legend, FitNote(f.fit));
  svg << "</g>\n";
}

}  // namespace mocapnoise::cli::plot
