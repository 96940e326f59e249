// FitRigidBody: a body's pose per frame and its orientation noise (docs/method.md §14).

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

#include "body/body_frames.h"
#include "body/kabsch.h"
#include "body/pose_series.h"
#include "body/reference_shape.h"
#include "body/visible_sets.h"
#include "mocapnoise/body.h"
#include "mocapnoise/error.h"
#include "util/format.h"

namespace mocapnoise {

namespace {

std::string Fmt(double v) { return util::FormatNumber("%.3g", v); }

[[noreturn]] void Fail(const Recording& rec, const BodyDefinition& body,
                       const std::string& expected, const std::string& found) {
  throw InputError(rec.path, FilePosition::None(), expected + " (body '" + body.name + "')", found);
}

// mm per unit of a marker's coordinates; 0 for a unit that is no length.
double MillimetresPer(const std::string& unit) {
  if (unit == "mm") return 1;
  if (unit == "cm") return 10;
  if (unit == "m") return 1000;
  return 0;
}

body::BodyFrames Gather(const Recording& rec, const BodyDefinition& body) {
  body::BodyFrames f;
  f.frames = rec.frames;
  f.markers = body.markers.size();
  f.position_mm.assign(f.frames * f.markers, Eigen::Vector3d::Zero());
  f.valid.assign(f.frames, 0);
  for (size_t i = 0; i < body.markers.size(); ++i) {
    const MarkerTrack* track = nullptr;
    for (const MarkerTrack& m : rec.markers) {
      if (m.label == body.markers[i]) track = &m;
    }
    if (!track && rec.markers.empty()) {
      Fail(rec, body,
           "a marker label of the recording (--body fits markers; this file has no markers" +
               std::string(rec.pose_bodies.empty() ? ")"
                                                   : ": its 6DOF bodies are already channels "
                                                     "NAME.rx .. .tz)"),
           "'" + body.markers[i] + "'");
    }
    if (!track) {
      std::string known;
      for (const MarkerTrack& m : rec.markers) known += (known.empty() ? "" : ", ") + m.label;
      if (known.size() > 200) known = known.substr(0, 200) + "...";
      Fail(rec, body, "a marker label of the recording (known: " + known + ")",
           "'" + body.markers[i] + "'");
    }
    const std::string unit = track->unit.empty() ? rec.unit : track->unit;
    const double mm = MillimetresPer(unit);
    if (mm == 0) {
      Fail(rec, body, "marker coordinates in mm, cm or m", "'" + unit + "' for " + track->label);
    }
    if (track->flags.size() != rec.frames || track->x.size() != rec.frames ||
        track->y.size() != rec.frames || track->z.size() != rec.frames) {
      Fail(rec, body, "marker " + track->label + " decoded with its three axes",
           "a marker the reader was asked to leave out");
    }
    for (size_t k = 0; k < rec.frames; ++k) {
      const Eigen::Vector3d p(track->x[k], track->y[k], track->z[k]);
      if (!track->valid(k) || !p.allFinite()) continue;
      f.position_mm[k * f.markers + i] = mm * p;
      f.valid[k] |= uint64_t{1} << i;
    }
  }
  return f;
}

// Why no reference shape could be estimated: collinear markers or too few valid together.
[[noreturn]] void NoShape(const Recording& rec, const BodyDefinition& body,
                          const body::BodyFrames& f) {
  size_t best = 0;
  for (size_t k = 0; k < f.frames; ++k) {
    if (std::popcount(f.valid[k]) > std::popcount(f.valid[best])) best = k;
  }
  const int most = f.frames ? std::popcount(f.valid[best]) : 0;
  if (most < 3) {
    Fail(rec, body, "a frame in which at least 3 of its markers are valid",
         "at most " + std::to_string(most) + " valid together in " + std::to_string(f.frames) +
             " frames");
  }
  const body::PrincipalFrame p = body::PrincipalAxes(f.Positions(best), f.valid[best], nullptr);
  Fail(rec, body,
       "markers that span a plane (collinear or coincident markers leave the rotation about "
       "their line undetermined)",
       "collinear markers: RMS spread " + Fmt(std::sqrt(p.spread_mm2(1) / most)) +
           " mm off their common line against " + Fmt(std::sqrt(p.spread_mm2(0) / most)) +
           " mm along it (frame " + std::to_string(best + rec.first_frame_number) + ")");
}

// Above this many times the markers' own noise, fit_rms says the set is not rigid.
constexpr double kNonRigidRatio = 20;

// The markers' own position noise: the Hadamard deviation at tau0 per axis, HVAR(tau0) =
// <(p_{k+1} - 2 p_k + p_{k-1})^2> / 6 (Baugh 1971; sigma^2 for white noise sigma), pooled over
// the axes and markers (|d2p|^2 / 18 per three consecutive valid frames). Second differences, so
// that a steady motion does not count as noise; NaN without three such frames.
double MarkerHdevAtTau0(const body::BodyFrames& f) {
  double sum_mm2 = 0;
  size_t triples = 0;
  for (size_t k = 1; k + 1 < f.frames; ++k) {
    const uint64_t all = f.valid[k - 1] & f.valid[k] & f.valid[k + 1];
    for (size_t i = 0; i < f.markers; ++i) {
      if (!body::Uses(all, i)) continue;
      const auto p = [&](size_t frame) { return f.position_mm[frame * f.markers + i]; };
      sum_mm2 += (p(k + 1) - 2 * p(k) + p(k - 1)).squaredNorm();
      ++triples;
    }
  }
  return triples ? std::sqrt(sum_mm2 / (18 * double(triples))) : std::nan("");
}

// Warns where two of the shape's principal spreads are so close that the recording fixes the
// axes between them only loosely: an error dS_ab of the scatter's off-diagonal turns the axes by
// dS_ab / (S_a - S_b), and dS_ab has the standard error sqrt(sum_i (a_i^2 + b_i^2)) sigma_s, with
// sigma_s the error of a mean marker position (marker noise / sqrt(frames)). Across recordings
// the split of the noise between the two channels then differs (issue 15 outside tester: a
// square plate's rx and ry).
constexpr double kLooseAxesRad = 0.05;  // 3 degrees: a 0.25 % mix of two axes' variances
void WarnLooseAxes(const BodyMotion& m, const std::vector<Eigen::Vector3d>& shape,
                   std::vector<std::string>& warnings) {
  const size_t n = shape.size();
  // White marker noise from the fit residual: E[fit_rms^2] = sigma^2 (3n - 6) / n (§14.1).
  const double sigma_mm = m.overall_fit_rms_mm * std::sqrt(double(n) / double(3 * n - 6));
  const double sigma_shape_mm = sigma_mm / std::sqrt(double(std::max<int64_t>(m.fitted_frames, 1)));
  const char* axis = "xyz";
  for (int a = 0; a < 2; ++a) {
    const int b = a + 1;
    double spread_a = 0, spread_b = 0;
    for (const Eigen::Vector3d& p : shape) {
      spread_a += p(a) * p(a);
      spread_b += p(b) * p(b);
    }
    const double gap = spread_a - spread_b;  // principal axes: spread_a >= spread_b
    const double se_rad = gap > 1e-9 * spread_a
                              ? std::sqrt(spread_a + spread_b) * sigma_shape_mm / gap
                              : std::numeric_limits<double>::infinity();
    if (!(se_rad > kLooseAxesRad)) continue;
    const std::string pa = std::string(1, axis[a]), pb = std::string(1, axis[b]);
    warnings.push_back(
        m.name + ": its markers spread almost equally along its " + pa + " and " + pb +
        " axes (RMS " + util::FormatNumber("%.4g", std::sqrt(spread_a / double(n))) + " and " +
        util::FormatNumber("%.4g", std::sqrt(spread_b / double(n))) + " mm), so the shape " +
        (se_rad < 0.5 ? "fixes those axes only to within about " +
                            util::FormatNumber("%.2g", se_rad * 180 / std::numbers::pi) + " degrees"
                      : "does not fix those axes") +
        ": how the noise splits between " + m.name + ".r" + pa + " and " + m.name + ".r" + pb +
        " (and " + m.name + ".t" + pa + ", .t" + pb +
        ") is arbitrary and can differ between recordings of the same body; the sum of their "
        "variances does not");
  }
}

}  // namespace

BodyMotion FitRigidBody(const Recording& rec, const BodyDefinition& body) {
  if (body.markers.size() < 3 || body.markers.size() > 64) {
    throw SpecError("body '" + body.name + "': a rigid body needs 3 to 64 markers (got " +
                    std::to_string(body.markers.size()) + ")");
  }
  if (body.min_markers < 3 || body.min_markers > body.markers.size()) {
    throw SpecError("--body-min-markers " + std::to_string(body.min_markers) + ": body '" +
                    body.name + "' has " + std::to_string(body.markers.size()) +
                    " markers; the minimum must be 3 to " + std::to_string(body.markers.size()));
  }
  const body::BodyFrames frames = Gather(rec, body);
  const body::ShapeEstimate shape = body::EstimateShape(frames);
  if (shape.known == 0) NoShape(rec, body, frames);
  for (size_t i = 0; i < body.markers.size(); ++i) {
    if (!body::Uses(shape.known, i)) {
      Fail(rec, body, "every marker valid in some frame together with 3 others of the body",
           "marker " + body.markers[i] +
               " is never valid in the same frame as 3 other markers of the body");
    }
  }
  const uint64_t all = shape.known;
  if (!body::SpansPlane(shape.shape_mm, all)) NoShape(rec, body, frames);

  BodyMotion m;
  m.name = body.name;
  m.markers = body.markers;
  for (const Eigen::Vector3d& s : shape.shape_mm) m.shape_mm.push_back({s.x(), s.y(), s.z()});
  m.shape_iterations = shape.iterations;
  if (!shape.converged) {
    m.warnings.push_back(
        body.name + ": the reference shape still moved after " + std::to_string(shape.iterations) +
        " refinements: the markers may not be rigid (see " + body.name + ".fit_rms)");
  }
  // The pose of every frame that has one.
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<Eigen::Vector3d> origins;
  std::vector<size_t> fitted;
  std::vector<uint64_t> masks;
  body::FrameUsability usable(shape.shape_mm, all);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  m.fit_rms_mm.assign(rec.frames, nan);
  m.min_markers = body.min_markers;
  for (size_t k = 0; k < rec.frames; ++k) {
    const uint64_t mask = usable.Fitted(frames.valid[k]);
    if (mask == 0) {
      m.collinear_frames += std::popcount(frames.valid[k] & all) >= 3;
      continue;
    }
    if (size_t(std::popcount(mask)) < body.min_markers) {
      ++m.below_min_frames;
      continue;
    }
    const body::RigidFit fit = body::FitRigid(shape.shape_mm, frames.Positions(k), mask);
    rotations.push_back(fit.rotation);
    origins.push_back(fit.translation);
    fitted.push_back(k);
    masks.push_back(mask);
    m.fit_rms_mm[k] = fit.rms;
    if (mask != all) ++m.partial_frames;
  }
  m.fitted_frames = int64_t(fitted.size());
  double sum_sq_mm2 = 0;
  for (const size_t k : fitted) sum_sq_mm2 += m.fit_rms_mm[k] * m.fit_rms_mm[k];
  if (!fitted.empty()) m.overall_fit_rms_mm = std::sqrt(sum_sq_mm2 / double(fitted.size()));
  if (fitted.size() < 3) {
    Fail(rec, body,
         "at least 3 frames with " + std::to_string(body.min_markers) +
             " valid markers spanning a plane" +
             (body.min_markers > 3 ? " (--body-min-markers)" : ""),
         std::to_string(fitted.size()));
  }
  if (m.collinear_frames > 0) {
    m.warnings.push_back(body.name + ": " + std::to_string(m.collinear_frames) + " frames (" +
                         Fmt(100.0 * double(m.collinear_frames) / double(rec.frames)) +
                         " %) have 3 or more valid markers, but collinear in the reference "
                         "shape (the rotation about their line is undetermined): they are gaps");
  }
  m.visible_sets = body::DescribeVisibleSets(shape.shape_mm, body.markers, all, masks, fitted,
                                             rotations, origins);
  if (auto w = body::VisibleSetWarning(body.name, m.visible_sets)) m.warnings.push_back(*w);
  if (auto w = body::FitRmsLevelWarning(body.name, m.visible_sets)) m.warnings.push_back(*w);
  WarnLooseAxes(m, shape.shape_mm, m.warnings);
  // Rigid markers with white noise sigma give fit_rms <= sigma sqrt(3) (docs/method.md §14.1);
  // 20 times the markers' noise is no noise but a set that deforms (issue 15: RSHO, RHIP, RTHI,
  // RHEE of a walking subject, fit_rms 16 mm).
  const double noise_mm = MarkerHdevAtTau0(frames);
  if (m.overall_fit_rms_mm > kNonRigidRatio * noise_mm) {
    m.warnings.push_back(body.name + ": fit_rms " + Fmt(m.overall_fit_rms_mm) +
                         " mm is more than " + Fmt(kNonRigidRatio) +
                         " times the markers' own noise (HDEV at tau0 " + Fmt(noise_mm) +
                         " mm): the markers do not move as one rigid body, so " + body.name +
                         ".rx .. .tz hold its deformation, not orientation noise");
  }
  body::FillPoseSeries(rotations, origins, fitted, rec.frames, m);
  return m;
}

}  // namespace mocapnoise
