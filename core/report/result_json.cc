#include "mocapnoise/report/result_json.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mocapnoise/report/model_json.h"

namespace mocapnoise::report {

using nlohmann::json;

namespace {
json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// At most this many points of a channel's spectrum in the JSON (a 2^14-sample Welch segment
// has 8193 bins).
constexpr int kSpectrumPoints = 256;

// The Welch density decimated for size: bins 1 .. n-1 grouped into bands of equal width in
// log f, each given as its mean frequency and mean density (unit^2/Hz); low bins narrower than
// a band stay single. DC is left out (each segment's mean is removed).
json SpectrumJson(const PsdResult& psd) {
  const size_t n = psd.density.size();
  std::vector<double> f_hz, density;
  const double ratio = n > 2 ? std::pow(static_cast<double>(n - 1), 1.0 / kSpectrumPoints) : 2;
  double edge = 1;
  for (size_t lo = 1; lo < n;) {
    edge *= ratio;
    const size_t hi = std::max(lo + 1, std::min(n, static_cast<size_t>(std::ceil(edge))));
    double f = 0, d = 0;
    for (size_t k = lo; k < hi; ++k) {
      f += static_cast<double>(k) * psd.df_hz;
      d += psd.density[k];
    }
    f_hz.push_back(f / static_cast<double>(hi - lo));
    density.push_back(d / static_cast<double>(hi - lo));
    lo = hi;
  }
  return {{"f_hz", f_hz}, {"density", density}};
}
}  // namespace

json AnalysisToJson(const AnalysisResult& r) {
  const double tau0 = r.rate_hz > 0 ? 1.0 / r.rate_hz : 1.0;
  json j;
  j["schema"] = "mocapnoise.analysis/1";
  j["input"] = {{"path", r.path},       {"format", r.format},   {"frames", r.frames},
                {"rate_hz", r.rate_hz}, {"markers", r.markers}, {"unit", r.unit}};
  j["warnings"] = r.warnings;
  json channels = json::array();
  for (const ChannelResult& c : r.channels) {
    json ch = {{"name", c.name},
               {"unit", c.unit},
               {"samples", c.samples},
               {"valid", c.valid},
               {"hampel_replaced", c.hampel_replaced},
               {"data_type", std::string(DataTypeName(c.data_type))}};
    json curves = json::object();
    for (const auto& [e, points] : c.curves) {
      json arr = json::array();
      for (const DeviationPoint& p : points) {
        arr.push_back({{"m", p.m},
                       {"tau_s", p.tau_s},
                       {"dev", p.dev},
                       {"terms", p.terms},
                       {"edf", Finite(p.edf)},
                       {"alpha", p.alpha},
                       {"alpha_identified", p.alpha_identified},
                       {"lo", Finite(p.lo)},
                       {"hi", Finite(p.hi)},
                       {"bias_corrected", p.bias_corrected}});
      }
      curves[std::string(EstimatorName(e))] = arr;
    }
    ch["curves"] = curves;
    if (c.psd) {
      json peaks = json::array();
      for (const SpectralPeak& p : c.psd->peaks) {
        peaks.push_back(
            {{"f_hz", p.f_hz}, {"amplitude", p.amplitude}, {"significance", p.significance}});
      }
      ch["psd"] = {{"df_hz", c.psd->df_hz},
                   {"segments", c.psd->segments},
                   {"peaks", peaks},
                   {"spectrum", SpectrumJson(*c.psd)}};
    } else {
      ch["psd"] = nullptr;
    }
    ch["fit"] = c.fit ? FitToJson(c, *c.fit, tau0) : json(nullptr);
    channels.push_back(ch);
  }
  j["channels"] = channels;
  if (r.pair) {
    const PairStats& p = *r.pair;
    j["pair"] = {{"markers", {p.marker_a, p.marker_b}},
                 {"axis", std::string(1, p.axis)},
                 {"samples", p.samples},
                 {"mu1", p.mu1},
                 {"sigma1", p.sigma1},
                 {"mu2", p.mu2},
                 {"sigma2", p.sigma2},
                 {"cov12", p.cov12},
                 {"rho12", p.rho12},
                 {"mu_L", p.mu_L},
                 {"sigma_L", p.sigma_L},
                 {"mu_e", p.mu_e},
                 {"sigma_A1", p.sigma_A1},
                 {"sigma_A2", p.sigma_A2},
                 {"sigma_B", p.sigma_B},
                 {"sigma_C", p.sigma_C}};
  } else {
    j["pair"] = nullptr;
  }
  return j;
}

}  // namespace mocapnoise::report
