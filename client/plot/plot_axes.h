#pragma once
// One panel's log-log axes: whole decades around what it shows, the frame with its decade
// grid and tick labels (one style, plot_text.h), and the axis titles.

#include <ostream>
#include <string>
#include <vector>

namespace mocapnoise::cli::plot {

// Panel size in px; the right margin holds the legend, so it never hides a curve.
inline constexpr double kPanelWidth = 780, kPanelHeight = 400;
inline constexpr double kMarginLeft = 78, kMarginRight = 280, kMarginTop = 40, kMarginBottom = 52;

struct Area {
  double x0, x1, y0, y1;  // SVG coordinates of the plot area (y0 top)
};

struct Axes {
  double px = 0, py = 0;                      // the panel's top-left corner
  double lx0 = 0, lx1 = 1, ly0 = 0, ly1 = 1;  // log10 ranges (whole decades)

  double X(double v) const;  // v > 0
  double Y(double v) const;
  Area PlotArea() const;
  // A line of log-log slope `slope` through (tau, dev), clipped to the area: the end points,
  // or false when it misses the area.
  bool SlopeSegment(double tau, double dev, double slope, double out[4]) const;
};

// Whole decades covering xs and ys (positive finite values only; at least one decade each).
Axes AxesCovering(double px, double py, const std::vector<double>& xs,
                  const std::vector<double>& ys);

// Frame, decade grid, tick labels (class 'tick'), axis titles and the clip path `clip_id`.
void DrawAxes(std::ostream& svg, const Axes& a, const std::string& clip_id,
              const std::string& y_title, const std::string& x_title = "τ (s)");

}  // namespace mocapnoise::cli::plot
