#include "channel_summary.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "mocapnoise/report/analysis_csv.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

using nlohmann::json;

namespace {

std::string Short(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The deviation at one frame: the fitted white level when there is a usable fit, else the
// first curve's value at m = 1 (for white noise both are the RMS of one sample).
std::string PerFrame(const json& c, const std::string& unit, double rate_hz) {
  const std::string at = " per frame at " + Short(rate_hz) + " Hz";
  const json& fit = c["fit"];
  if (fit.is_object() && fit.contains("physical") && fit.value("h_0", 0.0) > 0) {
    return "white noise " + Short(fit["physical"].value("white_rms_per_frame", 0.0)) + " " + unit +
           " RMS" + at;
  }
  // TDEV is in unit·s and is no per-frame figure: another estimator's value at one frame first;
  // from TDEV alone the ADEV at one frame, sqrt(3) TDEV(tau0) / tau0 (TDEV = tau MDEV / sqrt(3),
  // IEEE Std 1139-2008 §3.2, and MDEV = ADEV at m = 1).
  for (const bool tdev : {false, true}) {
    for (const auto& [estimator, points] : c["curves"].items()) {
      if ((estimator == "tdev") != tdev || points.empty() || points[0].value("m", 0) != 1 ||
          !points[0]["dev"].is_number()) {
        continue;
      }
      if (!tdev) {
        return "noise " + Short(points[0]["dev"].get<double>()) + " " + unit + at + " (" +
               estimator + " at one frame)";
      }
      return "noise " + Short(std::sqrt(3.0) * points[0]["dev"].get<double>() * rate_hz) + " " +
             unit + at + " (adev at one frame, sqrt(3) tdev / tau0)";
    }
  }
  return "";
}

// Drift and random walk from the fit (nothing without one).
std::string Wander(const json& c, const std::string& unit) {
  const json& fit = c["fit"];
  if (!fit.is_object() || !fit.contains("physical")) return "";
  const json& p = fit["physical"];
  std::string out;
  if (p.value("drift_rate", 0.0) != 0) {
    out += "; drift " + Short(p.value("drift_rate", 0.0)) + " " + unit + "/s";
  }
  if (p.value("random_walk_k", 0.0) > 0) {
    out += "; random walk " + Short(p.value("random_walk_k", 0.0)) + " " + unit + "/√s";
  }
  for (const json& g : p["gauss_markov"]) {
    out += "; correlated " + Short(g.value("sigma", 0.0)) + " " + unit + " RMS over " +
           Short(g.value("tc_s", 0.0)) + " s";
  }
  for (const json& s : p["sinusoids"]) {
    out += "; oscillation " + Short(s.value("amplitude", 0.0)) + " " + unit + " peak at " +
           Short(s.value("f0_hz", 0.0)) + " Hz";
  }
  return out;
}

// The tau of the smallest deviation on the first curve; at the curve's end it is a bound.
std::string BestAveraging(const json& c, const std::string& unit) {
  for (const auto& [estimator, points] : c["curves"].items()) {
    double best = std::numeric_limits<double>::infinity(), tau = 0;
    size_t at = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (points[i]["dev"].is_number() && points[i]["dev"].get<double>() < best) {
        best = points[i]["dev"].get<double>();
        tau = points[i].value("tau_s", 0.0);
        at = i;
      }
    }
    if (tau <= 0) return "";
    const std::string dev_unit =
        report::DeviationUnit(unit, c.value("data_type", std::string("freq")), estimator);
    if (at + 1 == points.size() && points.size() > 1) {
      return "; " + estimator + " still falling at the longest tau, " + Short(tau) +
             " s: " + Short(best) + " " + dev_unit;
    }
    return "; best averaging time " + Short(tau) + " s at " + Short(best) + " " + dev_unit + " (" +
           estimator + ")";
  }
  return "";
}

}  // namespace

std::string ChannelSummary(const json& c, const double rate_hz) {
  std::string unit = report::Escaped(c.value("unit", std::string()));  // the file's own text
  if (unit.empty()) unit = "(unit)";
  std::string out = PerFrame(c, unit, rate_hz) + Wander(c, unit) + BestAveraging(c, unit);
  if (out.starts_with("; ")) out.erase(0, 2);
  return out;
}

}  // namespace mocapnoise::cli
