// MotionFromPoses and AddPoseChannels: a 6DOF export's poses as body channels.

#include <Eigen/Core>
#include <cmath>
#include <utility>

#include "body/pose_series.h"
#include "mocapnoise/error.h"
#include "mocapnoise/pose.h"

namespace mocapnoise {

BodyMotion MotionFromPoses(const PoseTrack& poses, const std::string& path) {
  BodyMotion m;
  m.name = poses.name;
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<Eigen::Vector3d> origins;
  std::vector<size_t> fitted;
  const size_t frames = poses.rotation.size();
  for (size_t k = 0; k < frames; ++k) {
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(i, j) = poses.rotation[k][3 * size_t(i) + size_t(j)];
    }
    const auto& t = poses.origin_mm[k];
    const Eigen::Vector3d origin(t[0], t[1], t[2]);
    if (!r.allFinite() || !origin.allFinite()) continue;  // a frame without a pose: a gap
    rotations.push_back(r);
    origins.push_back(origin);
    fitted.push_back(k);
  }
  m.fitted_frames = int64_t(fitted.size());
  if (fitted.size() < 3) {
    throw InputError(path, FilePosition::None(),
                     "at least 3 frames with a pose (body '" + poses.name + "')",
                     std::to_string(fitted.size()));
  }
  body::FillPoseSeries(rotations, origins, fitted, frames, m);
  return m;
}

std::vector<std::string> PoseChannelNames(const std::string& body) {
  std::vector<std::string> names = BodyChannelNames(body);
  names.pop_back();  // no fit_rms
  return names;
}

void AddPoseChannels(Recording& rec, const std::vector<PoseTrack>& poses) {
  for (const PoseTrack& p : poses) {
    const std::vector<std::string> names = PoseChannelNames(p.name);
    for (const std::string& n : names) {
      for (const SignalColumn& c : rec.columns) {
        if (c.name == n) {
          throw InputError(rec.path, FilePosition::None(), "one 6DOF body named '" + p.name + "'",
                           "channel " + n + " twice");
        }
      }
    }
    BodyMotion m = MotionFromPoses(p, rec.path);
    rec.pose_bodies.push_back({p.name, m.mean_rotation, m.mean_origin_mm, m.fitted_frames});
    for (double& x : m.rx_rad) x *= 1000;  // mrad, as for marker bodies
    for (double& x : m.ry_rad) x *= 1000;
    for (double& x : m.rz_rad) x *= 1000;
    std::vector<double>* series[] = {&m.rx_rad, &m.ry_rad, &m.rz_rad, &m.tx_mm, &m.ty_mm, &m.tz_mm};
    for (size_t c = 0; c < names.size(); ++c) {
      SignalColumn col;
      col.name = names[c];
      col.unit = c < 3 ? "mrad" : "mm";
      col.values = std::move(*series[c]);
      rec.columns.push_back(std::move(col));
    }
    rec.warnings.insert(rec.warnings.end(), m.warnings.begin(), m.warnings.end());
  }
}

}  // namespace mocapnoise
