// FillPoseSeries: a body's orientation and origin series from its per-frame poses.

#include "body/pose_series.h"

#include <limits>

#include "body/so3.h"

namespace mocapnoise::body {

void FillPoseSeries(const std::vector<Eigen::Matrix3d>& rotations,
                    const std::vector<Eigen::Vector3d>& origins, const std::vector<size_t>& fitted,
                    size_t frames, BodyMotion& m) {
  const KarcherMean mean = MeanRotation(rotations);
  if (!mean.converged) {
    m.warnings.push_back(m.name +
                         ": the mean rotation did not settle: the orientations spread over more "
                         "than a quarter turn, and rx, ry, rz are motion, not noise");
  }
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& t : origins) origin += t;
  origin /= double(origins.size());
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m.mean_rotation[3 * size_t(i) + size_t(j)] = mean.mean(i, j);
  }
  m.mean_origin_mm = {origin.x(), origin.y(), origin.z()};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto* v : {&m.rx_rad, &m.ry_rad, &m.rz_rad, &m.tx_mm, &m.ty_mm, &m.tz_mm}) {
    v->assign(frames, nan);
  }
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < fitted.size(); ++j) {
    const size_t k = fitted[j];
    // Continuous through a half turn from the mean (a turning body): no jumps of 2 pi, so the
    // static check sees the whole turn and the curves no wrap (docs/method.md §14.3).
    const Eigen::Vector3d phi = NearestTurn(Log(mean.mean.transpose() * rotations[j]), previous);
    previous = phi;
    const Eigen::Vector3d t = mean.mean.transpose() * (origins[j] - origin);
    m.rx_rad[k] = phi.x();
    m.ry_rad[k] = phi.y();
    m.rz_rad[k] = phi.z();
    m.tx_mm[k] = t.x();
    m.ty_mm[k] = t.y();
    m.tz_mm[k] = t.z();
  }
}

}  // namespace mocapnoise::body
