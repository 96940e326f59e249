// Rotations as 6DOF exports write them: quaternion, Euler angles, rotation vector, matrix.

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "body/so3.h"
#include "mocapnoise/pose.h"
#include "util/format.h"

namespace mocapnoise {

namespace {

RotationMatrix RowMajor(const Eigen::Matrix3d& r) {
  RotationMatrix a{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a[3 * size_t(i) + size_t(j)] = r(i, j);
  }
  return a;
}

RotationMatrix NoRotation() {
  RotationMatrix a{};
  a.fill(std::numeric_limits<double>::quiet_NaN());
  return a;
}

Eigen::Matrix3d AxisRotation(int axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

}  // namespace

std::optional<EulerSequence> ParseEulerSequence(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  EulerSequence s;
  const bool upper = text[0] >= 'X' && text[0] <= 'Z';
  s.intrinsic = upper;
  for (size_t i = 0; i < 3; ++i) {
    const char base = upper ? 'X' : 'x';
    const int axis = text[i] - base;
    if (axis < 0 || axis > 2) return std::nullopt;  // also rejects mixed case
    s.axes[i] = axis;
  }
  if (s.axes[0] == s.axes[1] || s.axes[1] == s.axes[2]) return std::nullopt;
  return s;
}

RotationMatrix RotationFromQuaternion(double w, double x, double y, double z) {
  const Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-6) return NoRotation();
  return RowMajor(q.normalized().toRotationMatrix());
}

RotationMatrix RotationFromEuler(const EulerSequence& s, double a_rad, double b_rad, double c_rad) {
  const Eigen::Matrix3d a = AxisRotation(s.axes[0], a_rad);
  const Eigen::Matrix3d b = AxisRotation(s.axes[1], b_rad);
  const Eigen::Matrix3d c = AxisRotation(s.axes[2], c_rad);
  return RowMajor(s.intrinsic ? Eigen::Matrix3d(a * b * c) : Eigen::Matrix3d(c * b * a));
}

RotationMatrix RotationFromVector(double x_rad, double y_rad, double z_rad) {
  const Eigen::Vector3d phi(x_rad, y_rad, z_rad);
  if (!phi.allFinite()) return NoRotation();
  return RowMajor(body::Exp(phi));
}

std::optional<RotationMatrix> NearestRotation(const RotationMatrix& m, double* deviation) {
  Eigen::Matrix3d a;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a(i, j) = m[3 * size_t(i) + size_t(j)];
  }
  if (!a.allFinite()) return std::nullopt;
  const double off = (a.transpose() * a - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (deviation) *deviation = off;
  if (!(off <= 0.01) || a.determinant() <= 0) return std::nullopt;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return RowMajor(svd.matrixU() * d * svd.matrixV().transpose());
}

std::string WhyNoRotation(const RotationMatrix& m) {
  Eigen::Matrix3d a;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) a(i, j) = m[3 * size_t(i) + size_t(j)];
  }
  if (!a.allFinite()) return "an entry that is not a number";
  const double off = (a.transpose() * a - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = a.determinant();
  const std::string d = util::FormatNumber("%.3g", det);
  if (off <= 0.01 && det > 0) return "";
  // An orthonormal matrix has determinant +1 or -1; -1 is a mirror image (a left-handed axis set).
  if (off <= 0.01) return "determinant " + d + ": a reflection, not a rotation";
  return "not orthonormal: largest |R^T R - I| entry " + util::FormatNumber("%.3g", off) +
         " (determinant " + d + ")";
}

}  // namespace mocapnoise
