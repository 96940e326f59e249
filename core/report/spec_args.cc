#include "mocapnoise/report/spec_args.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "mocapnoise/body.h"
#include "mocapnoise/error.h"

namespace mocapnoise::report {

// Splits on commas that are not inside parentheses, so dist(A,B) stays whole.
std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  int depth = 0;
  for (char c : s) {
    if (c == '(') ++depth;
    if (c == ')') --depth;
    if (c == ',' && depth == 0) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

void ApplyReadArgs(const SpecArgs& args, ReadOptions& options) {
  if (args.resample_hz && !(*args.resample_hz > 0 && std::isfinite(*args.resample_hz))) {
    throw SpecError("--resample must be a positive number of Hz");
  }
  if (!(args.max_gap_s >= 0) || !std::isfinite(args.max_gap_s)) {
    throw SpecError("--max-gap must be a number of seconds >= 0");
  }
  options.unit = args.unit;
  options.model_outputs = args.model_outputs;
  options.resample_hz = args.resample_hz;
  options.max_gap_s = args.max_gap_s;
  // Only the markers the channels need are decoded, and so statically checked: the same for
  // analyze, watch-dir's local check and a server job of the same words.
  options.channels = SplitList(args.channels);
  // A body needs its markers whole; with bodies and no --channels only they are analysed.
  for (const std::string& b : args.bodies) {
    for (const std::string& m : ParseBodyDefinition(b).markers) options.channels.push_back(m);
  }
}

namespace {
// "WINDOW_S[,STEP_S]", each a decimal number of seconds with an optional trailing 's' and
// spaces around it; an empty part (",10", "600,") is an error, not a default.
DynamicOptions ParseDynamic(const std::string& text) {
  const std::string usage =
      "--dynamic must be WINDOW_S[,STEP_S] in seconds (e.g. 600 or 600,60), got '" + text + "'";
  std::vector<std::string> parts(1);
  for (char c : text) {
    if (c == ',') {
      parts.emplace_back();
    } else {
      parts.back().push_back(c);
    }
  }
  if (parts.size() > 2) throw SpecError(usage);
  auto seconds = [&](std::string w, const char* what) {
    const auto first = w.find_first_not_of(' ');
    w = first == std::string::npos ? "" : w.substr(first, w.find_last_not_of(' ') - first + 1);
    if (!w.empty() && w.back() == 's') w.pop_back();
    char* end = nullptr;
    const double v = std::strtod(w.c_str(), &end);
    if (w.empty() || !end || *end != '\0' || w.find_first_of("xXpP") != std::string::npos) {
      throw SpecError(usage + ": no number of seconds for the " + what);
    }
    return v;
  };
  DynamicOptions d;
  d.window_s = seconds(parts[0], "window");
  if (parts.size() == 2) d.step_s = seconds(parts[1], "step");
  std::string error;
  if (!d.IsValid(&error)) throw SpecError(error);
  return d;
}
// --body-min-markers N | all: the fewest valid markers a frame of each body is fitted with.
void ApplyBodyMinMarkers(const std::string& text, std::vector<BodyDefinition>& bodies) {
  const std::string flag = "--body-min-markers '" + text + "'";
  if (text == "all") {
    for (BodyDefinition& b : bodies) b.min_markers = b.markers.size();
    return;
  }
  int n = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), n);
  if (ec != std::errc() || end != text.data() + text.size() || n < 3 || n > 64) {
    throw SpecError(flag + ": expected a number of markers from 3 to 64, or 'all'");
  }
  for (BodyDefinition& b : bodies) {
    if (size_t(n) > b.markers.size()) {
      throw SpecError(flag + ": body '" + b.name + "' has only " +
                      std::to_string(b.markers.size()) +
                      " markers (use 'all' for every body's own count)");
    }
    b.min_markers = size_t(n);
  }
}

}  // namespace

AnalysisSpec BuildSpec(const SpecArgs& args) {
  AnalysisSpec spec;
  if (!args.channels.empty()) spec.channels = SplitList(args.channels);
  if (args.bodies.size() > 64) {
    throw SpecError("--body: at most 64 bodies (got " + std::to_string(args.bodies.size()) + ")");
  }
  for (const std::string& b : args.bodies) spec.bodies.push_back(ParseBodyDefinition(b));
  ApplyBodyMinMarkers(args.body_min_markers, spec.bodies);
  spec.estimators.clear();
  for (const std::string& e : SplitList(args.estimators)) {
    auto est = ParseEstimator(e);
    if (!est)
      throw SpecError("--estimator: unknown estimator '" + e +
                      "' (use adev, oadev, mdev, tdev, hdev, ohdev, totdev)");
    spec.estimators.push_back(*est);
  }
  std::string error;
  auto grid = TauGrid::Parse(args.taus, &error);
  if (!grid) throw SpecError("--taus: " + error);
  spec.taus = *grid;
  if (args.data_type == "freq" || args.data_type == "frequency") {
    spec.data_type = DataType::kFrequency;
  } else if (args.data_type == "phase") {
    spec.data_type = DataType::kPhase;
  } else {
    throw SpecError("--data-type must be freq or phase (got '" + args.data_type + "')");
  }
  if (args.hampel == "off") {
    spec.hampel.enabled = false;
  } else {
    auto parts = SplitList(args.hampel);
    std::string w = parts.size() == 2 ? parts[0] : "";
    if (!w.empty() && w.back() == 's') w.pop_back();
    char* end = nullptr;
    double window = parts.size() == 2 ? std::strtod(w.c_str(), &end) : 0;
    bool ok = parts.size() == 2 && end && *end == '\0';
    double nsig = ok ? std::strtod(parts[1].c_str(), &end) : 0;
    ok = ok && end && *end == '\0';
    if (!ok)
      throw SpecError("--hampel must be off or WINDOW_S,NSIGMA (e.g. 1s,5 or 1,3), got '" +
                      args.hampel + "'");
    spec.hampel.window_s = window;
    spec.hampel.nsigma = nsig;
  }
  spec.curve.confidence = args.confidence;
  spec.curve.totdev_bias_correction = args.totdev_bias_correction;
  if (args.edf == "sampled") {
    spec.curve.edf_model = EdfModel::kSampled;
  } else if (args.edf == "stable32") {
    spec.curve.edf_model = EdfModel::kStable32;
  } else {
    throw SpecError("--edf must be sampled or stable32 (got '" + args.edf + "')");
  }
  if (args.alpha && (*args.alpha < -4 || *args.alpha > 2)) {
    throw SpecError(
        "--alpha must be an integer from -4 to 2 (S_y ~ f^alpha: 2 white PM, 1 "
        "flicker PM, 0 white FM, -1 flicker FM, -2 random-walk FM)");
  }
  spec.curve.fixed_alpha = args.alpha;
  spec.psd = args.psd;
  if (!args.dynamic.empty()) spec.dynamic = ParseDynamic(args.dynamic);
  spec.static_check.allow_motion = args.allow_motion;
  spec.static_check.limit_mm = args.static_limit_mm;
  spec.static_check.limit_mrad = args.static_limit_mrad;
  if (!spec.static_check.IsValid(&error)) {
    const bool mrad = !(args.static_limit_mrad > 0) || !std::isfinite(args.static_limit_mrad);
    const bool mm = !(args.static_limit_mm > 0) || !std::isfinite(args.static_limit_mm);
    throw SpecError(std::string(mrad && !mm ? "--static-limit-mrad: " : "--static-limit: ") +
                    error);
  }
  ReadOptions read;
  ApplyReadArgs(args, read);  // checks the reading words too
  if (!spec.IsValid(&error)) throw SpecError(error);
  if (args.fit != "none") {
    if (spec.data_type == DataType::kPhase) {
      throw SpecError(
          "--fit models frequency-type data (marker positions, docs/method.md §2); "
          "it cannot be used with --data-type phase");
    }
    FitOptions fo;
    if (args.fit == "auto" || args.fit == "varpro") {
      fo.method = FitMethod::kVarpro;
    } else if (args.fit == "sa-aco") {
      fo.method = FitMethod::kSaAco;
    } else if (args.fit == "lm") {
      fo.method = FitMethod::kLm;
    } else {
      throw SpecError("--fit must be auto, varpro, sa-aco, lm or none (got '" + args.fit + "')");
    }
    if (args.weights == "gls") {
      fo.weights = FitWeights::kGls;
    } else if (args.weights == "edf") {
      fo.weights = FitWeights::kEdf;
    } else if (args.weights == "paper") {
      fo.weights = FitWeights::kPaper;
    } else if (args.weights == "ols") {
      fo.weights = FitWeights::kOls;
    } else {
      throw SpecError("--weights must be gls, edf, paper or ols (got '" + args.weights + "')");
    }
    fo.gm = args.gm;
    fo.sin = args.sin;
    fo.bootstrap = args.bootstrap;
    fo.seed = args.seed;
    if (!fo.IsValid(&error)) throw SpecError(error);
    spec.fit = fo;
  } else if (args.gm || args.sin) {
    throw SpecError("--gm/--sin need --fit (auto, varpro, sa-aco or lm)");
  }

  return spec;
}

}  // namespace mocapnoise::report
