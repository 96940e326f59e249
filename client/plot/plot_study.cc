#include "plot/plot_study.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "plot/plot_axes.h"
#include "plot/plot_legend.h"
#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

using nlohmann::json;

namespace {

constexpr double kHeader = 44;

// Ten steps of a perceptually ordered palette (viridis), darkest first: the order of the
// colours is the order of the label.
constexpr const char* kFamily[] = {"#440154", "#482878", "#3e4a89", "#31688e", "#26828e",
                                   "#1f9e89", "#35b779", "#6ece58", "#b5de2b", "#dfc81a"};

std::string MemberColor(size_t k, size_t n) {
  const size_t steps = std::size(kFamily);
  const size_t i = n <= 1 ? 0 : k * (steps - 1) / (n - 1);
  return kFamily[std::min(i, steps - 1)];
}

std::string ValueText(const json& v) {
  return v.is_string() ? v.get<std::string>() : TrimmedValue(v.get<double>(), 4);
}

double Num(const json& v) { return v.is_number() ? v.get<double>() : NAN; }

void FamilyPanel(std::ostream& svg, const json& study, const json& ch, double px, double py,
                 const std::string& id) {
  std::vector<double> xs, ys;
  for (const json& c : ch["curves"]) {
    for (const json& p : c["points"]) {
      xs.push_back(Num(p["tau_s"]));
      for (const char* k : {"dev", "lo", "hi"}) ys.push_back(Num(p[k]));
    }
  }
  const Axes a = AxesCovering(px, py, xs, ys);
  const std::string unit = ch.value("unit", "mm");
  DrawAxes(svg, a, id, ch["estimator"].get<std::string>() + " (" + unit + ")");
  const size_t n = ch["curves"].size();
  svg << "<g clip-path='url(#" << id << ")'>\n";
  std::vector<LegendEntry> legend;
  for (size_t k = 0; k < n; ++k) {
    const json& pts = ch["curves"][k]["points"];
    const std::string color = MemberColor(k, n);
    std::ostringstream band, line;
    for (const json& p : pts) {
      if (Num(p["lo"]) > 0) band << a.X(Num(p["tau_s"])) << "," << a.Y(Num(p["lo"])) << " ";
    }
    for (auto it = pts.rbegin(); it != pts.rend(); ++it) {
      if (Num((*it)["hi"]) > 0)
        band << a.X(Num((*it)["tau_s"])) << "," << a.Y(Num((*it)["hi"])) << " ";
    }
    for (const json& p : pts) line << a.X(Num(p["tau_s"])) << "," << a.Y(Num(p["dev"])) << " ";
    svg << "<polygon class='band' points='" << band.str() << "' fill='" << color
        << "' fill-opacity='0.13' stroke='" << color
        << "' stroke-opacity='0.35' stroke-width='0.5'/>\n";
    svg << "<polyline class='member' points='" << line.str() << "' fill='none' stroke='" << color
        << "' stroke-width='1.6'/>\n";
    const json& m = study["members"][k];
    legend.push_back({LegendEntry::Kind::kMeasured, color,
                      study["by"].get<std::string>() + " = " + ValueText(m["value"]),
                      m["name"].get<std::string>()});
  }
  for (const json& an : study["anomalies"]) {
    if (an["channel"] != ch["name"]) continue;
    for (size_t k = 0; k < n; ++k) {
      if (ch["curves"][k]["member"] != an["to"]) continue;
      for (const json& p : ch["curves"][k]["points"]) {
        if (std::abs(Num(p["tau_s"]) / Num(an["tau_s"]) - 1) < 1e-9) {
          svg << "<circle class='anomaly' cx='" << a.X(Num(p["tau_s"])) << "' cy='"
              << a.Y(Num(p["dev"])) << "' r='7' fill='none' stroke='#d00' stroke-width='2'/>\n";
        }
      }
    }
  }
  svg << "</g>\n";
  const bool any = std::any_of(study["anomalies"].begin(), study["anomalies"].end(),
                               [&](const json& an) { return an["channel"] == ch["name"]; });
  DrawLegend(svg, a, legend,
             any ? "bands: bounds; red ring: more is worse" : "bands: the curves' bounds");
}

// The power-law coefficients of the fits against the label: log y (decades) or linear y,
// each coefficient divided by its largest value in the family.
struct CoefSeries {
  std::string key, title, color;
  std::vector<double> value, lo, hi;
};

std::vector<CoefSeries> Coefficients(const json& ch) {
  static const struct {
    const char* key;
    const char* title;
    const char* color;
  } kTerms[] = {{"h_m2", "h₋₂ random walk", "#1b9e77"},
                {"h_m1", "h₋₁ flicker", "#d95f02"},
                {"h_0", "h₀ white", "#7570b3"},
                {"h_1", "h₁ blue", "#e7298a"},
                {"h_2", "h₂ violet", "#66a61e"}};
  std::vector<CoefSeries> out;
  for (const auto& t : kTerms) {
    const json& s = ch["coefficients"][t.key];
    CoefSeries c{t.key, t.title, t.color, {}, {}, {}};
    bool any = false;
    for (size_t k = 0; k < s["value"].size(); ++k) {
      const double v = Num(s["value"][k]);
      c.value.push_back(v);
      const json& ci = s["ci95"][k];
      c.lo.push_back(ci.is_array() ? Num(ci[0]) : NAN);
      c.hi.push_back(ci.is_array() ? Num(ci[1]) : NAN);
      any = any || v > 0;
    }
    if (any) out.push_back(std::move(c));
  }
  return out;
}

struct LinearX {
  double v0, v1, x0, x1;
  double X(double v) const { return x0 + (v - v0) / (v1 - v0) * (x1 - x0); }
};

void CoefficientPanel(std::ostream& svg, const json& study, const json& ch, double px, double py,
                      bool log_y, const std::string& id) {
  const std::vector<CoefSeries> series = Coefficients(ch);
  const size_t n = study["members"].size();
  std::vector<double> xv;
  for (size_t k = 0; k < n; ++k) {
    const json& v = study["members"][k]["value"];
    xv.push_back(v.is_number() ? v.get<double>() : double(k));
  }
  Axes a;  // for the plot area and the legend; the x axis is linear in the label
  a.px = px;
  a.py = py;
  const Area p = a.PlotArea();
  const double pad = (xv.back() - xv.front()) * 0.05 + 1e-9;
  const LinearX lx{xv.front() - pad, xv.back() + pad, p.x0, p.x1};
  // Log: decades from the largest value down to at most 8 decades (numerical zeros of a
  // fit, 1e-20 beside 1e-6, would flatten every other series); linear: 0 .. 1.05 of each
  // series' maximum.
  // The values set the axis, not the bars: a term the fit can hardly see has an interval
  // spanning tens of decades, which would push every value off the bottom. Bars are clipped.
  double top = 0;
  for (const CoefSeries& s : series) {
    for (double v : s.value) top = std::max(top, std::isfinite(v) ? v : 0.0);
  }
  double floor_v = top;
  for (const CoefSeries& s : series) {
    for (double v : s.value) {
      if (v > top * 1e-8) floor_v = std::min(floor_v, v);
    }
  }
  const double ly1 = top > 0 ? std::ceil(std::log10(top)) : 0;
  const double ly0 = std::min(ly1 - 1, top > 0 ? std::floor(std::log10(floor_v)) : -1);
  auto y_of = [&](const CoefSeries& s, double v) {
    if (log_y) return p.y1 - (std::log10(v) - ly0) / (ly1 - ly0) * (p.y1 - p.y0);
    const double mx = *std::max_element(s.value.begin(), s.value.end(),
                                        [](double x, double y) { return !(x >= y); });
    return p.y1 - v / (1.05 * mx) * (p.y1 - p.y0);
  };
  svg << "<rect x='" << p.x0 << "' y='" << p.y0 << "' width='" << p.x1 - p.x0 << "' height='"
      << p.y1 - p.y0 << "' fill='none' stroke='#333'/>\n";
  svg << "<clipPath id='" << id << "'><rect x='" << p.x0 << "' y='" << p.y0 << "' width='"
      << p.x1 - p.x0 << "' height='" << p.y1 - p.y0 << "'/></clipPath>\n";
  for (size_t k = 0; k < n; ++k) {
    svg << "<line x1='" << lx.X(xv[k]) << "' y1='" << p.y0 << "' x2='" << lx.X(xv[k]) << "' y2='"
        << p.y1 << "' stroke='#eee'/><text class='tick' x='" << lx.X(xv[k]) << "' y='" << p.y1 + 17
        << "' font-size='11' text-anchor='middle'>"
        << XmlEscaped(ValueText(study["members"][k]["value"])) << "</text>\n";
  }
  if (log_y) {
    for (int d = int(ly0); d <= int(ly1); ++d) {
      const double y = p.y1 - (d - ly0) / (ly1 - ly0) * (p.y1 - p.y0);
      svg << "<line x1='" << p.x0 << "' y1='" << y << "' x2='" << p.x1 << "' y2='" << y
          << "' stroke='#ddd'/><text class='tick' x='" << p.x0 - 6 << "' y='" << y + 4
          << "' font-size='11' text-anchor='end'>" << DecadeLabel(d) << "</text>\n";
    }
  } else {
    for (int i = 0; i <= 4; ++i) {
      const double y = p.y1 - i / 4.2 * (p.y1 - p.y0);
      svg << "<line x1='" << p.x0 << "' y1='" << y << "' x2='" << p.x1 << "' y2='" << y
          << "' stroke='#ddd'/><text class='tick' x='" << p.x0 - 6 << "' y='" << y + 4
          << "' font-size='11' text-anchor='end'>" << TrimmedValue(i / 4.0, 2) << "</text>\n";
    }
  }
  svg << "<text x='" << (p.x0 + p.x1) / 2 << "' y='" << p.y1 + 38
      << "' font-size='12' text-anchor='middle'>" << XmlEscaped(study["by"].get<std::string>())
      << "</text>\n";
  const std::string y_title =
      log_y ? "coefficient (units in the legend)" : "coefficient / its family maximum (linear)";
  svg << "<text transform='translate(" << px + 22 << "," << (p.y0 + p.y1) / 2
      << ") rotate(-90)' font-size='12' text-anchor='middle'>" << XmlEscaped(y_title)
      << "</text>\n";
  svg << "<g clip-path='url(#" << id << ")'>\n";
  std::vector<LegendEntry> legend;
  for (const CoefSeries& s : series) {
    std::ostringstream line;
    for (size_t k = 0; k < s.value.size(); ++k) {
      const double v = s.value[k];
      if (!(v > 0) || (log_y && std::log10(v) < ly0)) continue;
      const double x = lx.X(xv[k]), y = y_of(s, v);
      line << x << "," << y << " ";
      if (s.lo[k] > 0 && s.hi[k] > 0) {
        svg << "<line class='ci' x1='" << x << "' y1='"
            << y_of(s, std::max(s.lo[k], std::pow(10.0, ly0))) << "' x2='" << x << "' y2='"
            << y_of(s, log_y ? std::min(s.hi[k], std::pow(10.0, ly1)) : s.hi[k]) << "' stroke='"
            << s.color << "' stroke-opacity='0.6'/>";
      }
      svg << "<circle cx='" << x << "' cy='" << y << "' r='3' fill='" << s.color << "'/>\n";
    }
    svg << "<polyline class='coefficient' points='" << line.str() << "' fill='none' stroke='"
        << s.color << "' stroke-width='1.5'/>\n";
    const json& units = ch["coefficients"]["units"];
    legend.push_back(
        {LegendEntry::Kind::kMeasured, s.color, s.title,
         units.is_object() && units.contains(s.key) ? units[s.key].get<std::string>() : ""});
  }
  svg << "</g>\n";
  DrawLegend(svg, a, legend,
             series.empty()
                 ? "no fit: run compare --fit auto"
                 : (log_y ? "bars: 95 % intervals; < 10" + Superscript(int(ly0)) + " not drawn"
                          : "bars: 95 % intervals"));
}

// Every member's fitted Gauss-Markov terms, q_c against T_c on log-log axes (the paper's
// Fig. 16), in the member's colour; terms of one track (matched across members by T_c) joined.
void GaussMarkovPanel(std::ostream& svg, const json& study, const json& ch, double px, double py,
                      const std::string& id) {
  const json& gm = ch["coefficients"]["gauss_markov"];
  std::vector<double> xs, ys;
  for (const json& terms : gm) {
    if (!terms.is_array()) continue;
    for (const json& g : terms) {
      if (Num(g["tc_s"]) > 0 && Num(g["qc"]) > 0) {
        xs.push_back(Num(g["tc_s"]));
        ys.push_back(Num(g["qc"]));
      }
    }
  }
  const Axes a = AxesCovering(px, py, xs, ys);
  const json& units = ch["coefficients"]["units"];
  const std::string qc_unit =
      units.is_object() && units.contains("qc") ? units["qc"].get<std::string>() : "";
  DrawAxes(svg, a, id, "q_c" + (qc_unit.empty() ? "" : " (" + qc_unit + ")"), "T_c (s)");
  svg << "<g clip-path='url(#" << id << ")'>\n";
  const size_t n = gm.size();
  if (ch["coefficients"].contains("gauss_markov_tracks")) {
    for (const json& t : ch["coefficients"]["gauss_markov_tracks"]) {
      std::ostringstream line;
      for (size_t k = 0; k < t["tc_s"].size(); ++k) {
        if (Num(t["tc_s"][k]) > 0)
          line << a.X(Num(t["tc_s"][k])) << "," << a.Y(Num(t["qc"][k])) << " ";
      }
      svg << "<polyline class='track' points='" << line.str()
          << "' fill='none' stroke='#999' stroke-width='1' stroke-dasharray='3,3'/>\n";
    }
  }
  std::vector<LegendEntry> legend;
  for (size_t k = 0; k < n; ++k) {
    const std::string color = MemberColor(k, n);
    if (gm[k].is_array()) {
      for (const json& g : gm[k]) {
        if (!(Num(g["tc_s"]) > 0 && Num(g["qc"]) > 0)) continue;
        svg << "<circle class='gm' cx='" << a.X(Num(g["tc_s"])) << "' cy='" << a.Y(Num(g["qc"]))
            << "' r='4' fill='" << color << "'/>\n";
      }
    }
    const json& m = study["members"][k];
    legend.push_back({LegendEntry::Kind::kMeasured, color,
                      study["by"].get<std::string>() + " = " + ValueText(m["value"]),
                      m["name"].get<std::string>()});
  }
  svg << "</g>\n";
  DrawLegend(svg, a, legend,
             xs.empty() ? "no Gauss-Markov term fitted (compare --fit auto)"
                        : "dashed: one term across members");
}

}  // namespace

std::string StudySvg(const json& study, const std::vector<std::string>& channels) {
  std::vector<const json*> rows;
  for (const json& ch : study["channels"]) {
    if (channels.empty() || std::find(channels.begin(), channels.end(),
                                      ch["name"].get<std::string>()) != channels.end())
      rows.push_back(&ch);
  }
  const double width = 4 * kPanelWidth, height = kHeader + kPanelHeight * double(rows.size());
  std::ostringstream svg;
  svg.precision(6);
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << height
      << "' viewBox='0 0 " << width << " " << height << "' font-family='sans-serif'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n";
  svg << "<text x='16' y='26' font-size='15'>study of " << study["members"].size() << " members by "
      << XmlEscaped(study["by"].get<std::string>()) << ": " << study["anomalies"].size()
      << " more-is-worse anomal" << (study["anomalies"].size() == 1 ? "y" : "ies") << "</text>\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    const json& ch = *rows[r];
    const double py = kHeader + kPanelHeight * double(r);
    const std::string title = ch["name"].get<std::string>();
    for (int col = 0; col < 4; ++col) {
      static const char* kTitles[] = {"", " — fitted coefficients (log)",
                                      " — fitted coefficients (linear)",
                                      " — Gauss-Markov terms, q_c against T_c"};
      svg << "<text class='title' x='" << col * kPanelWidth + kMarginLeft << "' y='" << py + 24
          << "' font-size='14'>" << XmlEscaped(title + kTitles[col]) << "</text>\n";
    }
    const std::string id = "c" + std::to_string(r);
    FamilyPanel(svg, study, ch, 0, py, id + "f");
    CoefficientPanel(svg, study, ch, kPanelWidth, py, true, id + "l");
    CoefficientPanel(svg, study, ch, 2 * kPanelWidth, py, false, id + "n");
    GaussMarkovPanel(svg, study, ch, 3 * kPanelWidth, py, id + "g");
  }
  svg << "</svg>\n";
  return svg.str();
}

std::string StudyFileName(const std::string& channel) {
  std::string name = "study-";
  for (char c : channel) name += std::isalnum(static_cast<unsigned char>(c)) || c == '.' ? c : '_';
  return name + ".svg";
}

}  // namespace mocapnoise::cli::plot
