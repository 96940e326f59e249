#include "plot/plot_legend.h"

#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

namespace {

constexpr double kTitleLine = 15, kDetailLine = 13;

void Swatch(std::ostream& svg, const LegendEntry& e, double x, double y) {
  using Kind = LegendEntry::Kind;
  auto line = [&](const char* style) {
    svg << "<line x1='" << x << "' y1='" << y << "' x2='" << x + 22 << "' y2='" << y << "' stroke='"
        << e.color << "' " << style << "/>";
  };
  switch (e.kind) {
    case Kind::kMeasured:
      line("stroke-width='1.5'");
      svg << "<circle cx='" << x + 11 << "' cy='" << y << "' r='2.5' fill='" << e.color << "'/>";
      break;
    case Kind::kBand:
      svg << "<rect x='" << x << "' y='" << y - 5 << "' width='22' height='10' fill='" << e.color
          << "' fill-opacity='0.25'/>";
      break;
    case Kind::kComponent:
      line("stroke-width='1.5' stroke-dasharray='5,3'");
      break;
    case Kind::kTotal:
      line("stroke-width='2'");
      break;
    case Kind::kSlopes:
      line("stroke-width='1' stroke-dasharray='1,3'");
      break;
  }
}

}  // namespace

void DrawLegend(std::ostream& svg, const Axes& a, const std::vector<LegendEntry>& entries,
                const std::string& note) {
  const Area p = a.PlotArea();
  const double x = p.x1 + 14, width = kMarginRight - 24;
  // Second lines are dropped when they would not fit beside the plot area.
  double height = 8 + (note.empty() ? 0 : kDetailLine);
  double with_details = height;
  for (const LegendEntry& e : entries) {
    height += kTitleLine;
    with_details += kTitleLine + (e.detail.empty() ? 0 : kDetailLine);
  }
  const bool details = with_details <= p.y1 - p.y0 + kMarginBottom - 8;
  if (details) height = with_details;
  svg << "<rect x='" << x - 6 << "' y='" << p.y0 << "' width='" << width << "' height='" << height
      << "' fill='white' stroke='#bbb'/>\n";
  double y = p.y0 + 4;
  for (const LegendEntry& e : entries) {
    y += kTitleLine;
    Swatch(svg, e, x, y - 4);
    svg << "<text class='legend' x='" << x + 28 << "' y='" << y << "' font-size='11'>"
        << XmlEscaped(e.title) << "</text>\n";
    if (details && !e.detail.empty()) {
      y += kDetailLine;
      svg << "<text class='legend' x='" << x + 28 << "' y='" << y << "' font-size='10' fill='#555'>"
          << XmlEscaped(e.detail) << "</text>\n";
    }
  }
  if (!note.empty()) {
    y += kDetailLine;
    svg << "<text class='legend' x='" << x << "' y='" << y << "' font-size='10' fill='#555'>"
        << XmlEscaped(note) << "</text>\n";
  }
}

}  // namespace mocapnoise::cli::plot
