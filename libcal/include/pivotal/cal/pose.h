#pragma once
// Poses, their frame naming convention, and the checks every rotation passes
// before pivotal uses it.

#include <Eigen/Geometry>
#include <cstdint>

namespace pivotal {

/// A rigid transform named by the frames it connects: `b_from_a` maps a point
/// expressed in frame a into frame b,
///
///     x_b = b_from_a * x_a = R * x_a + t.
///
/// `tracker_from_sensor` therefore holds the sensor's rotation R_i and
/// position x_i in tracker coordinates (Eq. 1: g = x + R p), and poses compose
/// right to left: reference_from_sensor = reference_from_tracker *
/// tracker_from_sensor. Lengths are millimetres.
using Pose = Eigen::Isometry3d;

/// Why a pose can or cannot be used. Only kOk poses enter any computation;
/// the others are kept and counted so that reports say what was dropped.
enum class PoseStatus : std::uint8_t {
  kOk = 0,
  kInvalid,         ///< the source marked it not OK (missing, out of volume, ...)
  kMissing,         ///< the source has no value for this tool in this frame
  kNonFinite,       ///< NaN or Inf in the rotation or translation (or, from a file, a coordinate beyond 1 km)
  kNotOrthonormal,  ///< |RᵀR − I| beyond tolerance, or a reflection
  kZeroQuaternion,  ///< quaternion of (near) zero length, or far from unit
  kStale,           ///< too old to be paired with the frame (live sources)
  /// Bit for bit the pose of the sample before: a tracker or recorder that
  /// re-sends its last pose when it has no new one; not a new measurement.
  kRepeated,
};

const char* toString(PoseStatus status);

/// Tolerance on max|RᵀR − I|: files print about 6 significant digits and
/// OpenIGTLink sends float32, so real rotations are off by up to ~1e-3.
inline constexpr double kOrthonormalTolerance = 2e-3;

/// Checks a rotation; within tolerance it is re-orthonormalized in place (the
/// nearest rotation, by SVD). `error_out`, if given, receives max|RᵀR − I|.
PoseStatus sanitizeRotation(Eigen::Matrix3d& rotation, double tolerance = kOrthonormalTolerance,
                            double* error_out = nullptr);

/// Checks translation for NaN/Inf and the rotation as above, in place.
PoseStatus sanitizePose(Pose& pose, double tolerance = kOrthonormalTolerance);

/// Builds a rotation from a quaternion (w scalar); a quaternion whose norm is
/// off unit by more than `tolerance` (zero length included) is refused.
PoseStatus rotationFromQuaternion(double w, double x, double y, double z, Eigen::Matrix3d& rotation,
                                  double tolerance = kOrthonormalTolerance);

/// Rotation angle between two rotations, radians, in [0, π].
double rotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace pivotal
