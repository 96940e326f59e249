#include "plot/plot_baseline.h"

#include <cstdio>

#include "plot/plot_text.h"

namespace mocapnoise::cli::plot {

namespace {

using nlohmann::json;

constexpr const char* kBandColor = "#636363";

const char* VerdictColor(const std::string& verdict) {
  if (verdict == "alert") return "#cb181d";
  if (verdict == "warn") return "#ec7014";
  return "#238b45";
}

double Num(const json& v, const char* key) {
  const auto it = v.find(key);
  return it != v.end() && it->is_number() ? it->get<double>() : 0.0;
}

}  // namespace

std::string ChannelKind(const std::string& channel) {
  if (channel.rfind("dist(", 0) == 0) return "distance";
  const auto dot = channel.rfind('.');
  if (dot != std::string::npos && channel.size() - dot == 2) return channel.substr(dot + 1);
  return channel;
}

std::vector<BaselineMark> BaselineMarks(const json& analysis, const std::string& channel_name,
                                        const std::string& estimator) {
  std::vector<BaselineMark> out;
  const auto check = analysis.find("room_check");
  if (check == analysis.end() || !check->is_object()) return out;
  const std::string verdict = check->value("verdict", std::string());
  if (verdict != "ok" && verdict != "warn" && verdict != "alert") return out;
  const std::string kind = ChannelKind(channel_name);
  for (const json& v : check->value("values", json::array())) {
    if (!v.is_object() || v.value("kind", std::string()) != kind ||
        v.value("estimator", std::string()) != estimator) {
      continue;
    }
    BaselineMark m{v.value("key", std::string()),
                   v.value("verdict", std::string()),
                   Num(v, "tau_s"),
                   Num(v, "value_mm"),
                   Num(v, "baseline_geomean_mm"),
                   Num(v, "band_low_mm"),
                   Num(v, "band_high_mm")};
    if (m.tau_s > 0 && m.value_mm > 0 && m.low_mm > 0 && m.high_mm > m.low_mm) out.push_back(m);
  }
  return out;
}

std::vector<LegendEntry> DrawBaseline(std::ostream& svg, const Axes& a,
                                      const std::vector<BaselineMark>& marks, const json& check) {
  if (marks.empty()) return {};
  constexpr double kHalfWidth = kBaselineMarkHalfWidthPx;
  for (const BaselineMark& m : marks) {
    const double x = a.X(m.tau_s), top = a.Y(m.high_mm), bottom = a.Y(m.low_mm);
    svg << "<rect class='baseline-band' data-key='" << XmlEscaped(m.key) << "' data-tau-s='"
        << m.tau_s << "' data-low-mm='" << m.low_mm << "' data-high-mm='" << m.high_mm << "' x='"
        << x - kHalfWidth << "' y='" << top << "' width='" << 2 * kHalfWidth << "' height='"
        << bottom - top << "' fill='" << kBandColor << "' fill-opacity='0.3' stroke='" << kBandColor
        << "' stroke-width='0.8'/>"
        << "<line class='baseline-geomean' data-key='" << XmlEscaped(m.key) << "' data-mm='"
        << m.geomean_mm << "' x1='" << x - kHalfWidth << "' x2='" << x + kHalfWidth << "' y1='"
        << a.Y(m.geomean_mm) << "' y2='" << a.Y(m.geomean_mm) << "' stroke='" << kBandColor
        << "' stroke-width='1.5'/>\n";
  }
  // The checked values last: on top of the curve, in their verdict's colour.
  for (const BaselineMark& m : marks) {
    const double x = a.X(m.tau_s), y = a.Y(m.value_mm);
    svg << "<path class='checked-value' data-key='" << XmlEscaped(m.key) << "' data-verdict='"
        << XmlEscaped(m.verdict) << "' data-mm='" << m.value_mm << "' data-x='" << x << "' data-y='"
        << y << "' d='M" << x << "," << y - 5 << " L" << x + 5 << "," << y << " L" << x << ","
        << y + 5 << " L" << x - 5 << "," << y << " Z' fill='" << VerdictColor(m.verdict)
        << "' stroke='white' stroke-width='0.8'/>\n";
  }
  char detail[96];
  std::snprintf(detail, sizeof detail, "geomean·exp(±%.2f·sd); above: alert",
                check.value("alert_t", 0.0));
  const std::string verdict = check.value("verdict", std::string());
  return {{LegendEntry::Kind::kBand, kBandColor,
           "baseline " + check.value("baseline", std::string()) + ": band", detail},
          {LegendEntry::Kind::kMeasured, VerdictColor(verdict), "check " + verdict + ": ◆ value",
           "green ok, orange warn, red alert"}};
}

}  // namespace mocapnoise::cli::plot
