#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace mocapnoise::cli {
namespace {

using nlohmann::json;

constexpr double kPanelW = 700, kPanelH = 400;
// The right margin holds the legend, so it never hides the curve.
constexpr double kLeft = 78, kRight = 170, kTop = 42, kBottom = 52;
// One colour per component name, the same in every panel.
const char* ComponentColor(const std::string& name) {
  static const std::pair<const char*, const char*> fixed[] = {
      {"white", "#66a61e"},          {"random_walk", "#7570b3"},    {"flicker", "#a6761d"},
      {"blue", "#1f78b4"},           {"violet", "#e7298a"},         {"drift", "#666666"},
      {"gauss_markov_1", "#1b9e77"}, {"gauss_markov_2", "#d95f02"}, {"gauss_markov_3", "#b15928"},
      {"gauss_markov_4", "#6a3d9a"}, {"sinusoid_1", "#e6ab02"},     {"sinusoid_2", "#8c2d04"}};
  for (const auto& [n, c] : fixed) {
    if (name == n) return c;
  }
  return "#999999";
}

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

std::string TickLabel(int decade) {
  if (decade >= -2 && decade <= 3) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::pow(10.0, decade));
    return buf;
  }
  return "1e" + std::to_string(decade);
}

struct Axes {
  double x0, y0;              // panel origin
  double lx0, lx1, ly0, ly1;  // log10 ranges
  double X(double v) const {
    return x0 + kLeft + (std::log10(v) - lx0) / (lx1 - lx0) * (kPanelW - kLeft - kRight);
  }
  double Y(double v) const {
    return y0 + kPanelH - kBottom -
           (std::log10(v) - ly0) / (ly1 - ly0) * (kPanelH - kTop - kBottom);
  }
};

std::string Polyline(const Axes& a, const std::vector<double>& x, const std::vector<double>& y) {
  std::ostringstream o;
  o.precision(6);
  for (size_t i = 0; i < x.size(); ++i) {
    if (!(y[i] > 0) || !(x[i] > 0)) continue;
    o << a.X(x[i]) << "," << a.Y(y[i]) << " ";
  }
  return o.str();
}

// One channel's curve as the JSON has it, and its fit (when there is one).
struct ChannelCurve {
  std::string estimator;
  std::vector<double> tau, dev, lo, hi;  // lo/hi 0 where the JSON has no bound
  const json* fit = nullptr;
  std::vector<double> model_tau, model_dev;
};

ChannelCurve ReadChannelCurve(const json& ch) {
  ChannelCurve cc;
  const json& curves = ch["curves"];
  cc.estimator = curves.begin().key();
  for (const auto& p : curves.begin().value()) {
    cc.tau.push_back(p["tau_s"]);
    cc.dev.push_back(p["dev"]);
    cc.lo.push_back(p["lo"].is_number() ? p["lo"].get<double>() : 0.0);
    cc.hi.push_back(p["hi"].is_number() ? p["hi"].get<double>() : 0.0);
  }
  cc.fit = ch.contains("fit") && ch["fit"].is_object() ? &ch["fit"] : nullptr;
  if (cc.fit) {
    for (const auto& p : (*cc.fit)["model_curve"]) {
      cc.model_tau.push_back(p["tau_s"]);
      cc.model_dev.push_back(p["dev"]);
    }
  }
  return cc;
}

// Whole decades around the curve, its bounds and the fitted total, for panel `panel`.
Axes AxesFor(const ChannelCurve& cc, int panel, int cols) {
  double xmin = *std::min_element(cc.tau.begin(), cc.tau.end()),
         xmax = *std::max_element(cc.tau.begin(), cc.tau.end());
  double ymin = HUGE_VAL, ymax = 0;
  for (size_t i = 0; i < cc.dev.size(); ++i) {
    ymin = std::min(ymin, cc.lo[i] > 0 ? cc.lo[i] : cc.dev[i]);
    ymax = std::max(ymax, cc.hi[i] > 0 ? cc.hi[i] : cc.dev[i]);
  }
  for (double v : cc.model_dev) ymax = std::max(ymax, v);
  ymin /= 5;  // room for the components below the measured curve
  const int row = panel / cols;
  Axes a{double(panel % cols) * kPanelW, 30 + double(row) * kPanelH,   std::floor(std::log10(xmin)),
         std::ceil(std::log10(xmax)),    std::floor(std::log10(ymin)), std::ceil(std::log10(ymax))};
  if (a.ly1 - a.ly0 < 1) a.ly1 = a.ly0 + 1;
  return a;
}

// The plot area of a panel in SVG coordinates.
struct Area {
  double x0, x1, y0, y1;
};

Area PlotArea(const Axes& a) {
  return {a.x0 + kLeft, a.x0 + kPanelW - kRight, a.y0 + kTop, a.y0 + kPanelH - kBottom};
}

// Frame, clip path, decade grid with labels, axis titles and the panel title.
void DrawFrame(std::ostream& svg, const Axes& a, int panel, const json& ch,
               const ChannelCurve& cc) {
  const Area p = PlotArea(a);
  svg << "<g>\n<rect x='" << p.x0 << "' y='" << p.y0 << "' width='" << p.x1 - p.x0 << "' height='"
      << p.y1 - p.y0 << "' fill='none' stroke='#333'/>\n";
  svg << "<clipPath id='clip" << panel << "'><rect x='" << p.x0 << "' y='" << p.y0 << "' width='"
      << p.x1 - p.x0 << "' height='" << p.y1 - p.y0 << "'/></clipPath>\n";
  for (int d = int(a.lx0); d <= int(a.lx1); ++d) {
    double x = a.X(std::pow(10.0, d));
    svg << "<line x1='" << x << "' y1='" << p.y0 << "' x2='" << x << "' y2='" << p.y1
        << "' stroke='#ddd'/>"
        << "<text x='" << x << "' y='" << p.y1 + 16 << "' font-size='11' text-anchor='middle'>"
        << TickLabel(d) << "</text>\n";
  }
  for (int d = int(a.ly0); d <= int(a.ly1); ++d) {
    double y = a.Y(std::pow(10.0, d));
    svg << "<line x1='" << p.x0 << "' y1='" << y << "' x2='" << p.x1 << "' y2='" << y
        << "' stroke='#ddd'/>"
        << "<text x='" << p.x0 - 6 << "' y='" << y + 4 << "' font-size='11' text-anchor='end'>"
        << TickLabel(d) << "</text>\n";
  }
  const std::string unit =
      ch["unit"].get<std::string>().empty() ? "" : " (" + ch["unit"].get<std::string>() + ")";
  svg << "<text x='" << (p.x0 + p.x1) / 2 << "' y='" << p.y1 + 36
      << "' font-size='12' text-anchor='middle'>τ (s)</text>\n"
      << "<text transform='translate(" << a.x0 + 18 << "," << (p.y0 + p.y1) / 2
      << ") rotate(-90)' font-size='12' text-anchor='middle'>" << Esc(cc.estimator) << unit
      << "</text>\n";
  std::string title = ch["name"].get<std::string>();
  if (cc.fit) {
    title += "   fit: " + std::to_string((*cc.fit)["gm"].get<int>()) + " GM, " +
             std::to_string((*cc.fit)["sin"].get<int>()) + " sinusoid(s), " +
             (*cc.fit)["termination"].get<std::string>();
  }
  svg << "<text x='" << p.x0 << "' y='" << p.y0 - 10 << "' font-size='13' font-weight='bold'>"
      << Esc(title) << "</text>\n";
}

using Legend = std::vector<std::pair<std::string, std::string>>;  // colour, text

// Band, measured curve, fit components and total, clipped to the panel; returns the legend.
Legend DrawCurves(std::ostream& svg, const Axes& a, int panel, const ChannelCurve& cc) {
  svg << "<g clip-path='url(#clip" << panel << ")'>\n";
  std::ostringstream band;
  band.precision(6);
  for (size_t i = 0; i < cc.tau.size(); ++i) {
    if (cc.lo[i] > 0) band << a.X(cc.tau[i]) << "," << a.Y(cc.lo[i]) << " ";
  }
  for (size_t i = cc.tau.size(); i-- > 0;) {
    if (cc.hi[i] > 0) band << a.X(cc.tau[i]) << "," << a.Y(cc.hi[i]) << " ";
  }
  svg << "<polygon points='" << band.str()
      << "' fill='#9ecae1' fill-opacity='0.5' stroke='none'/>\n";
  Legend legend = {{"#9ecae1", "confidence band"}, {"#08519c", "measured " + cc.estimator}};
  svg << "<polyline points='" << Polyline(a, cc.tau, cc.dev)
      << "' fill='none' stroke='#08519c' stroke-width='1.5'/>\n";
  for (size_t i = 0; i < cc.tau.size(); ++i) {
    svg << "<circle cx='" << a.X(cc.tau[i]) << "' cy='" << a.Y(cc.dev[i])
        << "' r='2.5' fill='#08519c'/>";
  }
  svg << "\n";
  if (cc.fit && cc.fit->contains("component_curves")) {
    const json& comp = (*cc.fit)["component_curves"];
    std::vector<double> ct = comp["tau_s"].get<std::vector<double>>();
    for (auto it = comp["dev"].begin(); it != comp["dev"].end(); ++it) {
      std::vector<double> v = it.value().get<std::vector<double>>();
      const char* color = ComponentColor(it.key());
      svg << "<polyline points='" << Polyline(a, ct, v) << "' fill='none' stroke='" << color
          << "' stroke-width='1.3' stroke-dasharray='5,3'/>\n";
      legend.push_back({color, it.key()});
    }
  }
  if (!cc.model_dev.empty()) {
    svg << "<polyline points='" << Polyline(a, cc.model_tau, cc.model_dev)
        << "' fill='none' stroke='#cb181d' stroke-width='2'/>\n";
    legend.push_back({"#cb181d", "fitted total"});
  }
  svg << "</g>\n";
  return legend;
}

// In the right margin, beside the panel's top: never over the curve.
void DrawLegend(std::ostream& svg, const Axes& a, const Legend& legend) {
  const Area p = PlotArea(a);
  const double lx = p.x1 + 14, ly = p.y0 + 8;
  svg << "<rect x='" << lx - 6 << "' y='" << ly - 4 << "' width='152' height='"
      << 16 * legend.size() + 6 << "' fill='white' fill-opacity='0.85' stroke='#bbb'/>\n";
  for (size_t i = 0; i < legend.size(); ++i) {
    const double y = ly + 8 + 16 * double(i);
    const bool dashed = i >= 2 && legend[i].second != "fitted total";
    svg << "<line x1='" << lx << "' y1='" << y << "' x2='" << lx + 22 << "' y2='" << y
        << "' stroke='" << legend[i].first << "' stroke-width='" << (i == 0 ? 8 : 2) << "'"
        << (dashed ? " stroke-dasharray='5,3'" : "") << "/>"
        << "<text x='" << lx + 28 << "' y='" << y + 4 << "' font-size='11'>"
        << Esc(legend[i].second) << "</text>\n";
  }
}

}  // namespace

std::string PlotSvg(const json& analysis) {
  const json& channels = analysis.at("channels");
  const int n = int(channels.size());
  const int cols = n > 1 ? 2 : 1;
  const int rows = (n + cols - 1) / cols;
  std::ostringstream svg;
  svg.precision(6);
  const double W = cols * kPanelW, H = rows * kPanelH + 30;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' viewBox='0 0 " << W << " " << H << "' font-family='DejaVu Sans, Arial, sans-serif'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n"
      << "<text x='10' y='20' font-size='14' font-weight='bold'>"
      << Esc(analysis["input"]["path"].get<std::string>()) << " — " << analysis["input"]["frames"]
      << " frames at " << analysis["input"]["rate_hz"] << " Hz</text>\n";
  for (int c = 0; c < n; ++c) {
    const json& ch = channels[size_t(c)];
    if (ch["curves"].empty()) continue;
    const ChannelCurve cc = ReadChannelCurve(ch);
    const Axes a = AxesFor(cc, c, cols);
    DrawFrame(svg, a, c, ch, cc);
    DrawLegend(svg, a, DrawCurves(svg, a, c, cc));
    svg << "</g>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace mocapnoise::cli
