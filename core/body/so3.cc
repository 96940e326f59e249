// SO(3) exponential, logarithm and Karcher mean (docs/method.md §14.3).

#include "body/so3.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace mocapnoise::body {

Eigen::Matrix3d Exp(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  // sin(theta/2)/theta = 1/2 - theta^2/48 + ...: the series below 1e-4 rad is exact to 1e-17.
  const double s = theta > 1e-4 ? std::sin(0.5 * theta) / theta : 0.5 - theta * theta / 48.0;
  const Eigen::Quaterniond q(std::cos(0.5 * theta), s * phi.x(), s * phi.y(), s * phi.z());
  return q.normalized().toRotationMatrix();
}

Eigen::Vector3d Log(const Eigen::Matrix3d& r) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // q and -q are the same rotation: take theta <= pi
  const Eigen::Vector3d v = q.vec();
  const double n = v.norm();
  // theta = 2 atan2(|v|, w) and phi = theta v / |v|; at |v| = 0 the limit 2 v / w.
  const double scale = n > 0 ? 2.0 * std::atan2(n, q.w()) / n : 2.0 / q.w();
  return scale * v;
}

Eigen::Vector3d NearestTurn(const Eigen::Vector3d& phi, const Eigen::Vector3d& previous) {
  const double theta = phi.norm();
  if (!(theta > 1e-12)) return phi;
  const Eigen::Vector3d u = phi / theta;
  constexpr double kTurn = 2 * 3.14159265358979323846;
  // |(theta + n turn) u - previous| is least for the n nearest (u . previous - theta) / turn.
  const double n = std::round((u.dot(previous) - theta) / kTurn);
  return n == 0 ? phi : Eigen::Vector3d((theta + n * kTurn) * u);
}

KarcherMean MeanRotation(std::span<const Eigen::Matrix3d> rotations) {
  KarcherMean k;
  if (rotations.empty()) return k;
  k.mean = rotations.front();
  constexpr int kMaxIterations = 100;
  for (k.iterations = 1; k.iterations <= kMaxIterations; ++k.iterations) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    for (const Eigen::Matrix3d& r : rotations) step += Log(k.mean.transpose() * r);
    step /= double(rotations.size());
    k.mean = k.mean * Exp(step);
    if (step.norm() < 1e-14) {
      k.converged = true;
      break;
    }
  }
  // Re-orthonormalise against drift from the repeated products.
  const Eigen::Quaterniond q(k.mean);
  k.mean = q.normalized().toRotationMatrix();
  k.iterations = std::min(k.iterations, kMaxIterations);
  return k;
}

}  // namespace mocapnoise::body
