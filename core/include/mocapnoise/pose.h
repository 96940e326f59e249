#pragma once
// Rigid-body poses given per frame by a 6DOF export (docs/method.md §14.6): the rotation as a
// quaternion, a rotation matrix, Euler angles of a named sequence or a rotation vector, and
// the body origin. They give the channels NAME.rx|ry|rz (mrad) and NAME.tx|ty|tz (mm) of
// body.h, computed as for a marker body (no fit_rms: there are no markers to fit).

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocapnoise/body.h"
#include "mocapnoise/recording.h"

namespace mocapnoise {

// Row-major 3x3 rotation, lab from body (p_lab = R p_body + t). NaN in every entry: no pose.
using RotationMatrix = std::array<double, 9>;

// One body's poses, one per frame of the recording.
struct PoseTrack {
  std::string name;
  std::vector<RotationMatrix> rotation;
  std::vector<std::array<double, 3>> origin_mm;  // NaN where the frame has no pose
};

// An Euler sequence: three axes (0 x, 1 y, 2 z), each differing from the next, and whether the
// rotations are about the rotated axes (intrinsic, written "XYZ") or the fixed lab axes
// (extrinsic, written "xyz"). Intrinsic "XYZ" of (a, b, c) is R = Rx(a) Ry(b) Rz(c); extrinsic
// "xyz" is R = Rz(c) Ry(b) Rx(a) (Diebel 2006, "Representing attitude", §5).
struct EulerSequence {
  std::array<int, 3> axes{};
  bool intrinsic = true;
};
// "XYZ", "ZYX", "ZXZ", ... (the 12 sequences; upper case intrinsic, lower case extrinsic).
std::optional<EulerSequence> ParseEulerSequence(std::string_view text);

// Unit quaternion (w, x, y, z) -> matrix (the quaternion is normalised; q and -q give the same
// matrix bit for bit, every entry being a product of two components). NaN entries for a
// quaternion of norm below 1e-6 or not finite.
RotationMatrix RotationFromQuaternion(double w, double x, double y, double z);
// Euler angles in rad.
RotationMatrix RotationFromEuler(const EulerSequence& sequence, double a_rad, double b_rad,
                                 double c_rad);
// Rotation vector (helical / axis-angle: axis times angle), rad.
RotationMatrix RotationFromVector(double x_rad, double y_rad, double z_rad);
// The rotation nearest to `m` in the Frobenius norm (the polar factor, through the SVD:
// Higham 1986), for matrices written with few decimals. nullopt when m is not within 0.01 of
// a rotation (max |M^T M - I| entry), which is no rotation matrix but a wrong layout.
std::optional<RotationMatrix> NearestRotation(const RotationMatrix& m, double* deviation = nullptr);
// Why NearestRotation refuses `m`, for an error message: "an entry that is not a number",
// "not orthonormal: largest |R^T R - I| entry 0.31", or "determinant -1: a reflection, not a
// rotation"; "" when it accepts m.
std::string WhyNoRotation(const RotationMatrix& m);

// The motion of one pose track: as FitRigidBody, with shape_mm, markers and fit_rms_mm empty.
// Throws InputError naming `path` when fewer than 3 frames have a pose.
BodyMotion MotionFromPoses(const PoseTrack& poses, const std::string& path);

// NAME.rx, .ry, .rz, .tx, .ty, .tz.
std::vector<std::string> PoseChannelNames(const std::string& body);

// Appends each track's six channels (PoseChannelNames) to recording.columns in mrad and mm
// and its warnings to recording.warnings. Throws InputError for a name whose channels the
// recording already has, and what MotionFromPoses throws.
void AddPoseChannels(Recording& recording, const std::vector<PoseTrack>& poses);

}  // namespace mocapnoise
