#include "plot/plot_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

namespace {

constexpr double kView = 420;  // px, each view's square plot area
constexpr double kLeft = 70, kTop = 60, kGap = 90, kBarWidth = 18;

// Viridis at five stops (matplotlib's table), linearly interpolated: perceptually ordered and
// readable in grey.
std::string Colour(double t) {
  static const std::array<std::array<double, 3>, 5> kStops = {
      {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  t = std::clamp(t, 0.0, 1.0) * 4;
  const size_t i = std::min<size_t>(size_t(t), 3);
  const double f = t - double(i);
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x",
                int(std::lround(kStops[i][0] + f * (kStops[i + 1][0] - kStops[i][0]))),
                int(std::lround(kStops[i][1] + f * (kStops[i + 1][1] - kStops[i][1]))),
                int(std::lround(kStops[i][2] + f * (kStops[i + 1][2] - kStops[i][2]))));
  return buf;
}

// A round tick step giving about five ticks over `span`.
double TickStep(double span) {
  const double raw = span / 5;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (raw <= m * p) return m * p;
  }
  return 10 * p;
}

// Plain millimetres (-2000, 500, 0.5): a floor plan reads better without powers of ten.
std::string TickLabel(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : int(std::ceil(-std::log10(step)));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

struct View {
  double px, py;  // top-left of the plot area
  double c0, c1;  // centre of the shown range on each axis (mm)
  double half;    // half the shown range (mm), the same on both axes
  int a0, a1;     // the axes shown (0 x, 1 y, 2 z)
  double X(double v) const { return px + kView * (0.5 + (v - c0) / (2 * half)); }
  double Y(double v) const { return py + kView * (0.5 - (v - c1) / (2 * half)); }
};

// "worst: LABEL" beside the ring, inside the view: right of the ring where it fits, else left
// of it, else against the view's right edge; below the ring when above it would leave the view.
// A label longer than the view keeps its end (the marker's name). Widths are estimated at
// kBoldCharPx per character (13 px bold sans-serif); the halo keeps it readable over discs.
struct WorstLabel {
  double x, y;
  std::string text;
};
constexpr double kBoldCharPx = 8, kLabelPad = 4;

size_t Characters(const std::string& s) {  // UTF-8 code points
  return size_t(std::count_if(s.begin(), s.end(), [](char c) { return (c & 0xC0) != 0x80; }));
}

WorstLabel PlaceWorstLabel(const View& v, double x, double y, const std::string& label) {
  WorstLabel l{x + 16, y - 10, "worst: " + label};
  const auto max_chars = size_t((kView - 2 * kLabelPad) / kBoldCharPx);
  if (Characters(l.text) > max_chars) {
    std::string tail = label;
    while (Characters(tail) + 8 > max_chars) {
      tail.erase(0, 1);
      while (!tail.empty() && (tail[0] & 0xC0) == 0x80) tail.erase(0, 1);
    }
    l.text = "worst: …" + tail;
  }
  const double width = kBoldCharPx * double(Characters(l.text));
  const double left = v.px + kLabelPad, right = v.px + kView - kLabelPad;
  if (l.x + width > right) l.x = x - 16 - width;
  if (l.x < left) l.x = std::max(left, right - width);
  if (l.y < v.py + 16) l.y = y + 26;
  return l;
}

void DrawView(std::ostream& svg, const View& v, const NoiseMap& map, size_t t, double lo,
              double hi) {
  const char* names[] = {"x", "y", "z"};
  svg << "<rect x='" << v.px << "' y='" << v.py << "' width='" << kView << "' height='" << kView
      << "' fill='#fafafa' stroke='#444'/>\n";
  const double step = TickStep(2 * v.half);
  for (int axis = 0; axis < 2; ++axis) {
    const double c = axis == 0 ? v.c0 : v.c1;
    for (double tick = std::ceil((c - v.half) / step) * step; tick <= c + v.half; tick += step) {
      const std::string label = TickLabel(std::abs(tick) < 1e-9 * step ? 0 : tick, step);
      if (axis == 0) {
        const double x = v.X(tick);
        svg << "<line x1='" << x << "' y1='" << v.py << "' x2='" << x << "' y2='" << v.py + kView
            << "' stroke='#ddd'/>\n<text class='tick' x='" << x << "' y='" << v.py + kView + 16
            << "' text-anchor='middle'>" << label << "</text>\n";
      } else {
        const double y = v.Y(tick);
        svg << "<line x1='" << v.px << "' y1='" << y << "' x2='" << v.px + kView << "' y2='" << y
            << "' stroke='#ddd'/>\n<text class='tick' x='" << v.px - 6 << "' y='" << y + 4
            << "' text-anchor='end'>" << label << "</text>\n";
      }
    }
  }
  svg << "<text x='" << v.px + kView / 2 << "' y='" << v.py + kView + 36
      << "' text-anchor='middle'>" << names[v.a0] << " (mm)</text>\n<text x='" << v.px - 52
      << "' y='" << v.py + kView / 2 << "' text-anchor='middle' transform='rotate(-90 " << v.px - 52
      << " " << v.py + kView / 2 << ")'>" << names[v.a1] << " (mm)</text>\n";
  for (const auto& c : map.cameras_mm) {
    const double x = v.X(c[size_t(v.a0)]), y = v.Y(c[size_t(v.a1)]);
    svg << "<path d='M" << x << "," << y - 8 << " l7,13 h-14 z' fill='none' stroke='#c04000' "
        << "stroke-width='2'><title>camera</title></path>\n";
  }
  const size_t worst = map.adev[t].worst;
  // Quietest first, so that where discs overlap (the side view) the noisier stays visible.
  std::vector<size_t> order(map.places.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return map.places[a].adev_mm[t] < map.places[b].adev_mm[t];
  });
  for (const size_t i : order) {
    const NoiseMapPlace& p = map.places[i];
    const double x = v.X(p.mean_mm[size_t(v.a0)]), y = v.Y(p.mean_mm[size_t(v.a1)]);
    const double f = hi > lo ? (p.adev_mm[t] - lo) / (hi - lo) : 0.5;
    svg << "<circle cx='" << x << "' cy='" << y << "' r='8' fill='" << Colour(f)
        << "' stroke='#222' stroke-width='0.6'><title>" << XmlEscaped(p.label) << ": "
        << FormatValue(p.adev_mm[t], 3) << " " << map.unit << "</title></circle>\n";
    if (i == worst) {
      const WorstLabel l = PlaceWorstLabel(v, x, y, p.label);
      svg << "<circle cx='" << x << "' cy='" << y << "' r='13' fill='none' stroke='#d00000' "
          << "stroke-width='2.5'/>\n<text x='" << l.x << "' y='" << l.y
          << "' fill='#d00000' font-weight='bold' stroke='white' stroke-width='3' "
          << "paint-order='stroke'>" << XmlEscaped(l.text) << "</text>\n";
    }
  }
}

}  // namespace

std::string NoiseMapSvg(const NoiseMap& map, size_t t) {
  std::array<double, 3> min{HUGE_VAL, HUGE_VAL, HUGE_VAL}, max{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  auto extend = [&](const std::array<double, 3>& p) {
    for (size_t a = 0; a < 3; ++a) {
      min[a] = std::min(min[a], p[a]);
      max[a] = std::max(max[a], p[a]);
    }
  };
  for (const NoiseMapPlace& p : map.places) extend(p.mean_mm);
  for (const auto& c : map.cameras_mm) extend(c);
  // One scale for both views (a millimetre is as long on every axis), 8 % margin.
  double half = 0;
  for (size_t a = 0; a < 3; ++a) half = std::max(half, 0.5 * (max[a] - min[a]));
  half = std::max(half * 1.08, 1.0);
  auto centre = [&](size_t a) { return 0.5 * (min[a] + max[a]); };
  const View xy{kLeft, kTop, centre(0), centre(1), half, 0, 1};
  const View xz{kLeft + kView + kGap, kTop, centre(0), centre(2), half, 0, 2};
  const double lo = map.adev[t].min, hi = map.adev[t].max;
  const double width = kLeft + 2 * kView + kGap + 130, height = kTop + kView + 90;
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height
      << "' font-family='sans-serif' font-size='13'>\n<style>.tick{font-size:11px;fill:#333}"
      << "</style>\n<rect width='100%' height='100%' fill='white'/>\n";
  svg << "<text x='" << kLeft
      << "' y='24' font-size='16' font-weight='bold'>Noise map: " << XmlEscaped(map.estimator)
      << " at τ = " << TrimmedValue(map.taus_s[t], 3) << " s, " << map.places.size()
      << " places; spread " << FormatValue(lo, 3) << " to " << FormatValue(hi, 3) << " " << map.unit
      << " (×" << TrimmedValue(map.adev[t].ratio, 3) << ")</text>\n";
  svg << "<text x='" << kLeft << "' y='44'>plan view (x-y)"
      << "</text><text x='" << xz.px << "' y='44'>side view (x-z)"
      << (map.cameras_mm.empty() ? "" : "; triangles: cameras") << "</text>\n";
  DrawView(svg, xy, map, t, lo, hi);
  DrawView(svg, xz, map, t, lo, hi);
  // A recording that moved maps motion, not noise: said on the figure too (issue 15).
  std::string moved;
  for (const auto& [path, check] : map.static_checks) {
    if (check.verdict != StaticVerdict::kNotStatic) continue;
    moved += (moved.empty() ? "" : ", ") + path + " (moved " +
             FormatValue(check.max_displacement_mm, 3) + " mm)";
  }
  if (!moved.empty()) {
    svg << "<text x='" << kLeft << "' y='" << kTop + kView + 66
        << "' fill='#d00000' font-weight='bold'>not static: " << XmlEscaped(moved)
        << ": the map shows motion, not noise</text>\n";
  }
  // Colour bar: low at the bottom.
  const double bx = xz.px + kView + 30;
  for (int i = 0; i < 50; ++i) {
    svg << "<rect x='" << bx << "' y='" << kTop + kView * (1 - (i + 1) / 50.0) << "' width='"
        << kBarWidth << "' height='" << kView / 50.0 + 0.5 << "' fill='" << Colour(i / 49.0)
        << "'/>\n";
  }
  svg << "<rect x='" << bx << "' y='" << kTop << "' width='" << kBarWidth << "' height='" << kView
      << "' fill='none' stroke='#444'/>\n<text class='tick' x='" << bx + kBarWidth + 4 << "' y='"
      << kTop + 10 << "'>" << FormatValue(hi, 3) << "</text>\n<text class='tick' x='"
      << bx + kBarWidth + 4 << "' y='" << kTop + kView << "'>" << FormatValue(lo, 3)
      << "</text>\n<text x='" << bx << "' y='" << kTop + kView + 36 << "'>"
      << XmlEscaped(map.estimator) << " (" << map.unit << ")</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace mocapnoise::cli::plot
