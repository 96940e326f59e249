#include "table.h"

#include <cstdio>
#include <string>

#include "channel_summary.h"
#include "mocapnoise/fit.h"
#include "mocapnoise/report/escape.h"

namespace mocapnoise::cli {

using nlohmann::json;

namespace {

using report::Escaped;

// A string field of the result, escaped: names, units and messages come from the recording
// (or, for a job, from whoever uploaded it) and must not reach the terminal raw.
std::string Text(const json& obj, const char* key) {
  return Escaped(obj.value(key, std::string()));
}

// A JSON number (null = not finite) in %e with `precision` significant digits, "-" if absent.
std::string Num(const json& v, int precision = 5) {
  if (!v.is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*e", precision - 1, v.get<double>());
  return buf;
}

// A JSON number printed with a one-value printf format, `missing` if absent.
std::string Formatted(const json& v, const char* format, const char* missing) {
  if (!v.is_number()) return missing;
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v.get<double>());
  return buf;
}

// The model in physical form: sigma per frame = sqrt(h_0 / (2 tau0)), K = pi sqrt(2 h_m2),
// sigma_GM = qc sqrt(Tc / 2), sinusoid RMS = A / sqrt 2 (derived in docs/method.md §9).
void WritePhysical(const json& p, const std::string& u, const json& units, std::ostream& out) {
  auto unit_of = [&](const char* key) { return units.value(key, std::string()); };
  out << "    physical: white " << Num(p["white_rms_per_frame"], 3) << " " << u
      << " RMS per frame = sqrt(h_0/(2 tau0)); random walk K " << Num(p["random_walk_k"], 3) << " "
      << unit_of("qc") << " = pi sqrt(2 h_m2); flicker floor " << Num(p["flicker_floor"], 3) << " "
      << u << "; drift " << Num(p["drift_rate"], 3) << " " << unit_of("drift") << "\n";
  for (size_t k = 0; k < p["gauss_markov"].size(); ++k) {
    const json& g = p["gauss_markov"][k];
    out << "    physical: GM" << k + 1 << " sigma_GM = qc sqrt(Tc/2) = " << Num(g["sigma"], 3)
        << " " << u << " RMS, correlation time " << Num(g["tc_s"], 3) << " s\n";
  }
  for (size_t k = 0; k < p["sinusoids"].size(); ++k) {
    const json& s = p["sinusoids"][k];
    out << "    physical: sin" << k + 1 << " " << Num(s["amplitude"], 3) << " " << u << " peak ("
        << Num(s["rms"], 3) << " " << u << " RMS) at " << Num(s["f0_hz"], 4) << " Hz, period "
        << Num(s["period_s"], 4) << " s\n";
  }
}

// ", detectability D" for the fit term `name`, read as the README reads it: "marginal" from 2
// to 5 standard errors, "not seen" below 2.
std::string Detectability(const json& f, const std::string& name) {
  for (const json& c : f.value("terms", json::array())) {
    if (c.value("name", "") != name || !c["detectability"].is_number()) continue;
    const double d = c["detectability"].get<double>();
    const char* reading = d < kNotSeenDetectability ? " (not seen)" : d < 5 ? " (marginal)" : "";
    return "   detectability " + Num(c["detectability"], 3) + reading;
  }
  return "";
}

// The fit's coefficients with their units in the channel's unit u, then in physical form
// (docs/method.md §9).
void WriteFit(const json& f, const std::string& u, std::ostream& out) {
  const json& ci = f["ci95"];
  const bool has_ci = ci.is_object();
  out << "  fit (" << f.value("method", "") << ", " << f.value("weights", "")
      << "): " << f.value("gm", 0) << " Gauss-Markov, " << f.value("sin", 0) << " sinusoid(s); "
      << f.value("termination", "") << ", deviance " << Num(f["deviance"], 4) << ", BIC "
      << Num(f["bic"], 4) << ", " << f.value("evaluations", 0) << " evaluations, "
      << Num(f["seconds"], 3) << " s\n";
  auto line = [&](const char* label, const char* key, const std::string& unit, const char* kind) {
    out << "    " << label << " = " << Num(f[key], 4) << " " << unit;
    if (has_ci) out << "   95% [" << Num(ci[key][0], 3) << ", " << Num(ci[key][1], 3) << "]";
    out << Detectability(f, kind) << "\n";
  };
  // The coefficients' units as the analysis states them (fit.units).
  const json& units = f.contains("units") && f["units"].is_object() ? f["units"] : json::object();
  auto unit_of = [&](const char* key) { return units.value(key, std::string()); };
  line("h_m2 (random walk)", "h_m2", unit_of("h_m2"), "random_walk");
  line("h_m1 (flicker)    ", "h_m1", unit_of("h_m1"), "flicker");
  line("h_0  (white)      ", "h_0", unit_of("h_0"), "white");
  line("h_1  (blue)       ", "h_1", unit_of("h_1"), "blue");
  line("h_2  (violet)     ", "h_2", unit_of("h_2"), "violet");
  const json& gm = f["gauss_markov"];
  for (size_t k = 0; k < gm.size(); ++k) {
    out << "    GM" << k + 1 << ": qc = " << Num(gm[k]["qc"], 4) << " " << unit_of("qc")
        << ", Tc = " << Num(gm[k]["tc_s"], 4) << " s";
    if (has_ci) {
      const json& c = ci["gauss_markov"][k];
      out << "   95% qc [" << Num(c["qc"][0], 3) << ", " << Num(c["qc"][1], 3) << "], Tc ["
          << Num(c["tc_s"][0], 3) << ", " << Num(c["tc_s"][1], 3) << "]";
    }
    out << Detectability(f, "gauss_markov_" + std::to_string(k + 1)) << "\n";
  }
  const json& sins = f["sinusoids"];
  for (size_t k = 0; k < sins.size(); ++k) {
    out << "    sin" << k + 1 << ": A = " << Num(sins[k]["amplitude"], 4) << " " << u
        << " (peak), f0 = " << Num(sins[k]["f0_hz"], 5) << " Hz";
    if (has_ci) {
      const json& c = ci["sinusoids"][k];
      out << "   95% A [" << Num(c["amplitude"][0], 3) << ", " << Num(c["amplitude"][1], 3)
          << "], f0 [" << Num(c["f0_hz"][0], 4) << ", " << Num(c["f0_hz"][1], 4) << "]";
    }
    out << Detectability(f, "sinusoid_" + std::to_string(k + 1)) << "\n";
  }
  if (f.contains("message")) out << "    note: " << Text(f, "message") << "\n";
  if (f.contains("physical")) WritePhysical(f["physical"], u, units, out);
  const json& g = f.value("goodness_of_fit", json());
  if (g.is_object()) {
    out << "    goodness of fit: p = " << Num(g["p_value"], 2) << " (" << g.value("statistic", "")
        << " " << Num(g["value"], 3) << " on " << g.value("dof", 0) << " degrees of freedom)"
        << (g.value("describes_curve", true) ? ""
                                             : "; WARNING: the model does not describe the curve")
        << "\n";
  }
}

void WriteStaticCheck(const json& s, std::ostream& out) {
  if (!s.is_object()) return;
  const std::string verdict = s.value("verdict", "");
  out << "static check: " << verdict;
  if (verdict != "not_checked") {
    const bool markers = s.contains("markers") && !s["markers"].empty();
    if (markers) {
      out << ", largest movement " << Formatted(s["max_displacement_mm"], "%.3g", "-") << " mm ("
          << Text(s, "worst_marker") << ", limit " << Formatted(s["limit_mm"], "%.3g", "-")
          << " mm)";
    }
    if (s.contains("bodies") && !s["bodies"].empty()) {
      out << (markers ? "; " : ", ") << "largest turn "
          << Formatted(s["max_rotation_mrad"], "%.3g", "-") << " mrad (" << Text(s, "worst_body")
          << ", limit " << Formatted(s["limit_mrad"], "%.3g", "-") << " mrad)";
      // The origins' largest move (issue 15: a body whose origin moved 8 mm read as still).
      const json* worst = nullptr;
      for (const json& b : s["bodies"]) {
        if (!b.value("origin_moved_mm", json()).is_number()) continue;
        if (!worst ||
            b["origin_moved_mm"].get<double>() > (*worst)["origin_moved_mm"].get<double>())
          worst = &b;
      }
      if (worst) {
        out << ", largest origin move " << Formatted((*worst)["origin_moved_mm"], "%.3g", "-")
            << " mm (" << Text(*worst, "name") << ", limit "
            << Formatted(s["limit_mm"], "%.3g", "-") << " mm)";
      }
    }
  } else if (s.contains("reason")) {
    out << " (" << Text(s, "reason") << ")";
  }
  if (verdict == "not_static") {
    out << (s.value("allow_motion", false) ? "; motion allowed (--allow-motion)"
                                           : "; WARNING: these curves describe motion, not noise");
  }
  out << "\n";
}

// The dynamic ADEV in brief: the windows, the test, each change point and gross event.
void WriteDynamic(const json& d, std::ostream& out) {
  const json& test = d["change_test"];
  out << "  dynamic: " << d["windows"].size() << " windows of "
      << Formatted(d["window_s"], "%g", "-") << " s every " << Formatted(d["step_s"], "%g", "-")
      << " s; " << d["change_points"].size() << " change point(s) (" << test.value("estimator", "")
      << ", " << test.value("tests", 0) << " tests, |z| > "
      << Formatted(test["z_threshold"], "%.3g", "-") << ")\n";
  for (const json& c : d["change_points"]) {
    out << "    at " << Formatted(c["t_s"], "%g", "-") << " s: " << test.value("estimator", "")
        << " x" << Formatted(c["ratio"], "%.3g", "-") << " at tau "
        << Formatted(c["tau_s"], "%g", "-") << " s (z " << Formatted(c["z"], "%.3g", "-")
        << ", significant at " << c["taus_s"].size() << " tau)\n";
  }
  if (d.value("gross_events_total", 0) > 0) {
    out << "    gross events replaced by the Hampel filter: " << d.value("gross_events_total", 0)
        << ", at";
    size_t shown = 0;
    for (const json& g : d["gross_events"]) {
      if (shown++ == 10) {
        out << " ...";
        break;
      }
      out << " " << Formatted(g["t_start_s"], "%g", "-") << " s";
    }
    out << "\n";
  }
}

// Each body's fitted frames, gaps and the frames fitted with fewer markers.
void WriteBodies(const json& bodies, std::ostream& out) {
  for (const json& b : bodies) {
    if (b.value("markers", json::array()).empty()) {  // a 6DOF export's body
      out << "body " << Text(b, "name") << ": " << b.value("fitted_frames", 0)
          << " frames with a pose (6DOF input: no markers, no fit_rms)\n";
      continue;
    }
    // The level of NAME.fit_rms (its curves are the ADEV of that series): sigma*sqrt((3n-6)/n)
    // for white marker noise sigma (docs/method.md §14.1).
    out << "body " << Text(b, "name") << ": " << b.value("fitted_frames", 0) << " frames fitted ("
        << b.value("partial_frames", 0) << " partial), fit_rms "
        << Formatted(b["fit_rms_mm"], "%.4g", "-") << " mm (RMS over the frames)\n";
    if (b.value("below_min_frames", 0) > 0) {
      out << "  " << b.value("below_min_frames", 0) << " frames with fewer than "
          << b.value("min_markers", 3) << " markers are gaps (--body-min-markers)\n";
    }
    if (b.value("collinear_frames", 0) > 0) {
      out << "  " << b.value("collinear_frames", 0)
          << " frames whose valid markers are collinear are gaps\n";
    }
    // The frames fitted with fewer markers, and how much noisier their pose is
    // (docs/method.md §14.4).
    const json sets = b.value("visible_sets", json::array());
    for (size_t i = 1; i < sets.size(); ++i) {
      const json& v = sets[i];
      std::string names;
      for (const json& m : v.value("markers", json::array())) {
        names += (names.empty() ? "" : ",") + Escaped(m.get<std::string>());
      }
      // Measured where the set has consecutive frames, else predicted from the shape.
      const auto gains = [&](const char* kind) {
        const json& measured = v[std::string(kind) + "_noise_gain_measured"];
        const bool has = measured.is_array() && measured.size() == 3 && measured[0].is_number();
        const json& g = has ? measured : v[std::string(kind) + "_noise_gain_predicted"];
        return Formatted(g[0], "%.2f", "-") + ", " + Formatted(g[1], "%.2f", "-") + ", " +
               Formatted(g[2], "%.2f", "-") + (has ? " (measured)" : " (predicted)");
      };
      out << "  " << v.value("frames", 0) << " frames fitted with " << names
          << ": noise times that with all markers: orientation about x, y, z "
          << gains("orientation") << "; origin " << gains("origin") << "\n";
    }
  }
}

}  // namespace

void WriteAnalysisTable(const json& a, std::ostream& out) {
  const json& in = a["input"];
  out << Text(in, "path") << ": " << Text(in, "format") << ", " << in.value("frames", 0)
      << " frames at " << in.value("rate_hz", 0.0) << " Hz, " << in["markers"].size()
      << " marker(s)\n";
  WriteStaticCheck(a.value("static_check", json()), out);
  if (in.contains("timing")) {
    const json& t = in["timing"];
    out << "time column " << Text(t, "column") << " (" << Text(t, "unit") << "): median interval "
        << Formatted(t["median_interval_s"], "%.4g", "-") << " s, mean "
        << Formatted(t["mean_interval_s"], "%.4g", "-") << " s, max "
        << Formatted(t["max_interval_s"], "%.4g", "-") << " s, " << t.value("off_grid", 0)
        << " off the grid";
    if (t["resampled_hz"].is_number()) {
      out << "; resampled onto " << Formatted(t["resampled_hz"], "%g", "-") << " Hz";
    }
    out << "\n";
  }
  for (const json& w : a.value("warnings", json::array())) {
    out << "warning: " << Escaped(w.get<std::string>()) << "\n";
  }
  for (const json& sk : a.value("skipped_channels", json::array())) {
    out << "skipped: " << Text(sk, "name") << " [" << Text(sk, "unit")
        << "]: " << Text(sk, "reason") << "\n";
  }
  WriteBodies(a.value("bodies", json::array()), out);
  for (const json& c : a["channels"]) {
    const std::string unit = Text(c, "unit");
    out << "\n"
        << Text(c, "name") << "  [" << (unit.empty() ? "unit" : unit) << ", "
        << c.value("data_type", "") << "-type, " << c.value("valid", 0) << "/"
        << c.value("samples", 0) << " valid, Hampel replaced " << c.value("hampel_replaced", 0)
        << "]\n";
    if (c.value("status", "ok") != "ok") {
      out << "  WARNING: " << c.value("status", "") << ": "
          << (c["reason"].is_string() ? Escaped(c["reason"].get<std::string>()) : "") << "\n";
    }
    const std::string summary = ChannelSummary(c, in.value("rate_hz", 0.0));
    if (!summary.empty()) out << "  " << summary << "\n";
    for (const auto& [estimator, points] : c["curves"].items()) {
      char line[256];
      // A deviation in another unit than the channel's (TDEV: unit·s) says so in its column.
      const std::string curve_unit =
          c.contains("curve_units") ? c["curve_units"].value(estimator, unit) : unit;
      const std::string heading =
          curve_unit == unit ? estimator : estimator + " (" + curve_unit + ")";
      std::snprintf(line, sizeof line, "  %10s %12s %12s %12s %12s %10s %10s %5s\n", "m", "tau_s",
                    heading.c_str(), "lo", "hi", "terms", "edf", "alpha");
      out << line;
      for (const json& p : points) {
        const std::string edf = Formatted(p["edf"], "%.4g", "-");
        std::snprintf(line, sizeof line, "  %10lld %12s %12s %12s %12s %10lld %10s %5d\n",
                      p.value("m", 0LL), Num(p["tau_s"]).c_str(), Num(p["dev"]).c_str(),
                      Num(p["lo"]).c_str(), Num(p["hi"]).c_str(), p.value("terms", 0LL),
                      edf.c_str(), p.value("alpha", 0));
        out << line;
      }
    }
    if (c["fit"].is_object()) WriteFit(c["fit"], unit.empty() ? "(unit)" : unit, out);
    if (c["psd"].is_object()) {
      const json& psd = c["psd"];
      out << "  PSD: " << psd.value("segments", 0) << " segments, df " << Num(psd["df_hz"], 3)
          << " Hz, " << psd["peaks"].size() << " line(s)";
      for (const json& p : psd["peaks"]) {
        out << "\n    f " << Num(p["f_hz"]) << " Hz  amplitude " << Num(p["amplitude"]) << " "
            << (unit.empty() ? "(unit)" : unit) << " peak  x" << Num(p["significance"], 3)
            << " over floor";
      }
      out << "\n";
    }
    if (c.contains("dynamic") && c["dynamic"].is_object()) WriteDynamic(c["dynamic"], out);
  }
  if (a.contains("pair") && a["pair"].is_object()) {
    const json& p = a["pair"];
    auto d = [&](const char* key) { return p.value(key, 0.0); };
    out << "\npair " << Escaped(p["markers"][0].get<std::string>()) << "/"
        << Escaped(p["markers"][1].get<std::string>()) << " along " << p.value("axis", "") << " ("
        << p.value("samples", 0) << " frames): mu1 " << d("mu1") << " sigma1 " << d("sigma1")
        << " mu2 " << d("mu2") << " sigma2 " << d("sigma2") << " cov12 " << d("cov12") << " rho12 "
        << d("rho12") << "\n  mu_L " << d("mu_L") << " sigma_L " << d("sigma_L") << " mu_e "
        << d("mu_e") << " sigma_A1 " << d("sigma_A1") << " sigma_A2 " << d("sigma_A2")
        << " sigma_B " << d("sigma_B") << " sigma_C " << d("sigma_C") << "\n";
  }
}

}  // namespace mocapnoise::cli
