#pragma once
// Rotations (internal to core/body): the exponential and logarithm maps of SO(3) and the
// Karcher (Riemannian) mean of a set of rotations.

#include <Eigen/Core>
#include <span>

namespace mocapnoise::body {

// Exp: rotation vector (rad) -> rotation matrix, through the unit quaternion
// (cos(theta/2), sin(theta/2) phi/theta) with a series for sin(theta/2)/theta near 0.
Eigen::Matrix3d Exp(const Eigen::Vector3d& phi);

// Log: rotation matrix -> rotation vector (rad), |phi| <= pi. Through the quaternion of R
// (Eigen's Shepperd-type conversion, which picks the largest diagonal term) and
// theta = 2 atan2(|v|, w): near the identity phi ~ 2 v / w keeps full relative precision,
// where acos((trace R - 1) / 2) loses half the digits (1e-6 rad would come out to ~1e-4).
Eigen::Vector3d Log(const Eigen::Matrix3d& r);

// The rotation vector of the same rotation as `phi` nearest to `previous`: phi's angle moved by
// whole turns along its axis ((theta + 2 pi n) u is one rotation for every n). Log jumps to the
// opposite side where a rotation passes a half turn (|phi| = pi); this keeps a series of
// rotation vectors continuous there. phi itself below 1e-12 rad (no axis to move along).
Eigen::Vector3d NearestTurn(const Eigen::Vector3d& phi, const Eigen::Vector3d& previous);

struct KarcherMean {
  Eigen::Matrix3d mean = Eigen::Matrix3d::Identity();
  int iterations = 0;
  bool converged = false;
};

// The Karcher mean of `rotations` (Moakher 2002, "Means and averaging in the group of
// rotations"; the fixed-point iteration of Manton 2004): Rbar <- Rbar Exp(mean_k
// Log(Rbar^T R_k)) from the first rotation until the step is below 1e-14 rad. Unique and
// reached when the rotations lie within pi/2 of one another (Karcher 1977).
KarcherMean MeanRotation(std::span<const Eigen::Matrix3d> rotations);

}  // namespace mocapnoise::body
