#include "plot/plot_axes.h"

#include <algorithm>
#include <cmath>

#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

double Axes::X(double v) const {
  const Area p = PlotArea();
  return p.x0 + (std::log10(v) - lx0) / (lx1 - lx0) * (p.x1 - p.x0);
}

double Axes::Y(double v) const {
  const Area p = PlotArea();
  return p.y1 - (std::log10(v) - ly0) / (ly1 - ly0) * (p.y1 - p.y0);
}

Area Axes::PlotArea() const {
  return {px + kMarginLeft, px + kPanelWidth - kMarginRight, py + kMarginTop,
          py + kPanelHeight - kMarginBottom};
}

bool Axes::SlopeSegment(double tau, double dev, double slope, double out[4]) const {
  // In log space the line is ly = b + slope * lx; clip [lx0, lx1] to where ly0 <= ly <= ly1.
  const double b = std::log10(dev) - slope * std::log10(tau);
  double t0 = lx0, t1 = lx1;
  if (slope != 0) {
    double a0 = (ly0 - b) / slope, a1 = (ly1 - b) / slope;
    if (a0 > a1) std::swap(a0, a1);
    t0 = std::max(t0, a0);
    t1 = std::min(t1, a1);
  } else if (b < ly0 || b > ly1) {
    return false;
  }
  if (!(t1 > t0)) return false;
  out[0] = X(std::pow(10.0, t0));
  out[1] = Y(std::pow(10.0, b + slope * t0));
  out[2] = X(std::pow(10.0, t1));
  out[3] = Y(std::pow(10.0, b + slope * t1));
  return true;
}

Axes AxesCovering(double px, double py, const std::vector<double>& xs,
                  const std::vector<double>& ys) {
  auto range = [](const std::vector<double>& v, double& lo, double& hi) {
    double mn = HUGE_VAL, mx = 0;
    for (double x : v) {
      if (!(x > 0) || !std::isfinite(x)) continue;
      mn = std::min(mn, x);
      mx = std::max(mx, x);
    }
    if (!(mx > 0)) mn = mx = 1;
    lo = std::floor(std::log10(mn));
    hi = std::ceil(std::log10(mx));
    if (hi - lo < 1) hi = lo + 1;
  };
  Axes a;
  a.px = px;
  a.py = py;
  range(xs, a.lx0, a.lx1);
  range(ys, a.ly0, a.ly1);
  return a;
}

void DrawAxes(std::ostream& svg, const Axes& a, const std::string& clip_id,
              const std::string& y_title, const std::string& x_title) {
  const Area p = a.PlotArea();
  svg << "<rect x='" << p.x0 << "' y='" << p.y0 << "' width='" << p.x1 - p.x0 << "' height='"
      << p.y1 - p.y0 << "' fill='none' stroke='#333'/>\n";
  svg << "<clipPath id='" << clip_id << "'><rect x='" << p.x0 << "' y='" << p.y0 << "' width='"
      << p.x1 - p.x0 << "' height='" << p.y1 - p.y0 << "'/></clipPath>\n";
  for (int d = int(a.lx0); d <= int(a.lx1); ++d) {
    const double x = a.X(std::pow(10.0, d));
    svg << "<line x1='" << x << "' y1='" << p.y0 << "' x2='" << x << "' y2='" << p.y1
        << "' stroke='#ddd'/><text class='tick' x='" << x << "' y='" << p.y1 + 17
        << "' font-size='11' text-anchor='middle'>" << DecadeLabel(d) << "</text>\n";
  }
  for (int d = int(a.ly0); d <= int(a.ly1); ++d) {
    const double y = a.Y(std::pow(10.0, d));
    svg << "<line x1='" << p.x0 << "' y1='" << y << "' x2='" << p.x1 << "' y2='" << y
        << "' stroke='#ddd'/><text class='tick' x='" << p.x0 - 6 << "' y='" << y + 4
        << "' font-size='11' text-anchor='end'>" << DecadeLabel(d) << "</text>\n";
  }
  svg << "<text x='" << (p.x0 + p.x1) / 2 << "' y='" << p.y1 + 38
      << "' font-size='12' text-anchor='middle'>" << XmlEscaped(x_title) << "</text>\n"
      << "<text transform='translate(" << a.px + 22 << "," << (p.y0 + p.y1) / 2
      << ") rotate(-90)' font-size='12' text-anchor='middle'>" << XmlEscaped(y_title)
      << "</text>\n";
}

}  // namespace mocapnoise::cli::plot
