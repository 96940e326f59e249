// WriteAnalysisCsv (analysis_csv.h): the curves, then the fit and the PSD as further sections.
// Text fields (channel names such as dist(A,B), units) are quoted per RFC 4180 when they hold a
// comma, a double quote or a line break (CsvField).

#include "mocapnoise/report/analysis_csv.h"

#include <cstdio>
#include <string>
#include <string_view>

namespace mocapnoise::report {

using nlohmann::json;

std::string CsvField(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';  // a quote inside a quoted field is doubled
    out += c;
  }
  return out + "\"";
}

std::string DeviationUnit(const std::string& unit, const std::string& data_type,
                          const std::string& estimator) {
  const bool tdev = estimator == "tdev";
  if (data_type != "phase") {
    if (!tdev) return unit;
    return unit.empty() ? "s" : unit + "·s";
  }
  if (tdev) return unit;
  if (unit == "s") return "";  // time error in seconds: fractional frequency
  return unit.empty() ? "1/s" : unit + "/s";
}

namespace {

std::string Cell(const json& v) {
  if (!v.is_number()) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v.get<double>());
  return buf;
}

// j[key], or null when j is not an object or has no such key.
json Get(const json& j, const char* key) {
  return j.is_object() && j.contains(key) ? j[key] : json();
}

bool AnyChannelHas(const json& a, const char* key) {
  for (const json& c : a["channels"]) {
    if (c.contains(key) && c[key].is_object()) return true;
  }
  return false;
}

// A fit term's row prefix, as in the coefficient rows: white, random_walk, ..., gm1, sin1.
std::string TermRowName(const json& t) {
  std::string name = t.value("name", "");
  for (const char* kind : {"gauss_markov_", "sinusoid_"}) {
    const std::string k = kind;
    if (name.rfind(k, 0) == 0) return (k[0] == 'g' ? "gm" : "sin") + name.substr(k.size());
  }
  return name;
}

// One row per fitted quantity: its value, unit and 95 % interval where the fit gave one; then
// each term's detectability and the goodness of fit.
void WriteFitSection(const json& a, std::ostream& out) {
  out << "\n# fit\nchannel,parameter,value,unit,ci95_lo,ci95_hi\n";
  for (const json& c : a["channels"]) {
    const json& f = c["fit"];
    if (!f.is_object()) continue;
    const std::string ch = CsvField(c.value("name", "")), u = c.value("unit", "");
    const json& ci = f["ci95"];
    auto row = [&](const std::string& name, const json& v, const std::string& unit,
                   const json& interval) {
      out << ch << "," << name << "," << Cell(v) << "," << CsvField(unit) << ",";
      if (interval.is_array() && interval.size() == 2) {
        out << Cell(interval[0]) << "," << Cell(interval[1]);
      } else {
        out << ",";
      }
      out << "\n";
    };
    auto ci_of = [&](const char* key) { return Get(ci, key); };
    // The coefficients' units as the analysis states them (fit.units).
    const json units = Get(f, "units");
    auto unit_of = [&](const char* key) {
      return units.is_object() ? units.value(key, std::string()) : std::string();
    };
    for (const char* key : {"h_m2", "h_m1", "h_0", "h_1", "h_2", "drift"})
      row(key, f[key], unit_of(key), ci_of(key));
    for (size_t k = 0; k < f["gauss_markov"].size(); ++k) {
      const std::string gm = "gm" + std::to_string(k + 1);
      const json cg = Get(ci, "gauss_markov").is_array() ? ci["gauss_markov"][k] : json();
      row(gm + "_qc", f["gauss_markov"][k]["qc"], unit_of("qc"), Get(cg, "qc"));
      row(gm + "_tc_s", f["gauss_markov"][k]["tc_s"], "s", Get(cg, "tc_s"));
    }
    for (size_t k = 0; k < f["sinusoids"].size(); ++k) {
      const std::string sn = "sin" + std::to_string(k + 1);
      const json cs = Get(ci, "sinusoids").is_array() ? ci["sinusoids"][k] : json();
      row(sn + "_amplitude", f["sinusoids"][k]["amplitude"], u, Get(cs, "amplitude"));
      row(sn + "_f0_hz", f["sinusoids"][k]["f0_hz"], "Hz", Get(cs, "f0_hz"));
    }
    const json p = Get(f, "physical");
    row("white_rms_per_frame", Get(p, "white_rms_per_frame"), u, json());
    row("random_walk_k", Get(p, "random_walk_k"), unit_of("qc"), json());
    row("flicker_floor", Get(p, "flicker_floor"), u, json());
    const json gms = Get(p, "gauss_markov"), sins = Get(p, "sinusoids");
    for (size_t k = 0; gms.is_array() && k < gms.size(); ++k) {
      row("gm" + std::to_string(k + 1) + "_sigma", Get(gms[k], "sigma"), u, json());
    }
    for (size_t k = 0; sins.is_array() && k < sins.size(); ++k) {
      row("sin" + std::to_string(k + 1) + "_rms", Get(sins[k], "rms"), u, json());
    }
    row("deviance", f["deviance"], "", json());
    row("bic", f["bic"], "", json());
    for (const json& t : Get(f, "terms").is_array() ? f["terms"] : json::array()) {
      row(TermRowName(t) + "_detectability", Get(t, "detectability"), "", json());
    }
    const json g = Get(f, "goodness_of_fit");
    if (g.is_object()) {
      row("goodness_of_fit_p", Get(g, "p_value"), "", json());
      row("goodness_of_fit_" + g.value("statistic", std::string("statistic")), Get(g, "value"), "",
          json());
    }
  }
}

// The detected lines (amplitude in the unit) and the decimated spectrum (density, unit^2/Hz).
void WritePsdSection(const json& a, std::ostream& out) {
  out << "\n# psd\nchannel,kind,f_hz,value,unit\n";
  for (const json& c : a["channels"]) {
    const json& psd = c["psd"];
    if (!psd.is_object()) continue;
    const std::string ch = CsvField(c.value("name", "")), u = c.value("unit", "");
    const std::string line_unit = CsvField(u), density_unit = CsvField(u + "^2/Hz");
    for (const json& p : psd["peaks"]) {
      out << ch << ",line," << Cell(p["f_hz"]) << "," << Cell(p["amplitude"]) << "," << line_unit
          << "\n";
    }
    const json sp = Get(psd, "spectrum");
    const json f = Get(sp, "f_hz"), d = Get(sp, "density");
    for (size_t i = 0; f.is_array() && d.is_array() && i < f.size() && i < d.size(); ++i) {
      out << ch << ",spectrum," << Cell(f[i]) << "," << Cell(d[i]) << "," << density_unit << "\n";
    }
  }
}

}  // namespace

void WriteAnalysisCsv(const json& a, std::ostream& out) {
  // unit last: the columns before it keep the places they had before it was added.
  out << "channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit\n";
  for (const json& c : a["channels"]) {
    const std::string ch = CsvField(c.value("name", ""));
    for (const auto& [estimator, points] : c["curves"].items()) {
      const std::string u = CsvField(
          DeviationUnit(c.value("unit", ""), c.value("data_type", std::string("freq")), estimator));
      for (const json& p : points) {
        out << ch << "," << estimator << "," << p.value("m", 0LL) << "," << Cell(p["tau_s"]) << ","
            << Cell(p["dev"]) << "," << Cell(p["lo"]) << "," << Cell(p["hi"]) << ","
            << p.value("terms", 0LL) << "," << Cell(p["edf"]) << "," << p.value("alpha", 0) << ","
            << u << "\n";
      }
    }
  }
  if (AnyChannelHas(a, "fit")) WriteFitSection(a, out);
  if (AnyChannelHas(a, "psd")) WritePsdSection(a, out);
}

}  // namespace mocapnoise::report
