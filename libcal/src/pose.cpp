#include "pivotal/cal/pose.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pivotal {

const char* toString(PoseStatus status) {
  switch (status) {
    case PoseStatus::kOk:
      return "OK";
    case PoseStatus::kInvalid:
      return "invalid (source status not OK)";
    case PoseStatus::kMissing:
      return "missing";
    case PoseStatus::kNonFinite:
      return "NaN, Inf or beyond 1 km";
    case PoseStatus::kNotOrthonormal:
      return "rotation not orthonormal";
    case PoseStatus::kZeroQuaternion:
      return "quaternion not of unit length";
    case PoseStatus::kStale:
      return "stale (too old to pair)";
    case PoseStatus::kRepeated:
      return "repeated (the same pose as the frame before)";
  }
  return "unknown";
}

PoseStatus sanitizeRotation(Eigen::Matrix3d& rotation, double tolerance, double* error_out) {
  if (!rotation.allFinite()) {
    if (error_out != nullptr) *error_out = std::numeric_limits<double>::infinity();
    return PoseStatus::kNonFinite;
  }
  // RᵀR is formed once per step: the error test and the next step share it.
  Eigen::Matrix3d rtr = rotation.transpose() * rotation;
  const double error = (rtr - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (error_out != nullptr) *error_out = error;
  if (error > tolerance || rotation.determinant() <= 0.0) return PoseStatus::kNotOrthonormal;
  // Nearest rotation in the Frobenius norm (the polar factor), by Björck's
  // iteration R ← R (3I − RᵀR)/2: quadratic convergence from within the
  // tolerance, a few 3×3 products instead of an SVD per pose.
  double e = error;
  for (int iter = 0; iter < 8 && e > 1e-15; ++iter) {
    rotation = rotation * (1.5 * Eigen::Matrix3d::Identity() - 0.5 * rtr);
    rtr = rotation.transpose() * rotation;
    e = (rtr - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  }
  return PoseStatus::kOk;
}

PoseStatus sanitizePose(Pose& pose, double tolerance) {
  if (!pose.translation().allFinite()) return PoseStatus::kNonFinite;
  Eigen::Matrix3d rotation = pose.linear();
  const PoseStatus status = sanitizeRotation(rotation, tolerance);
  if (status == PoseStatus::kOk) pose.linear() = rotation;
  pose.makeAffine();
  return status;
}

PoseStatus rotationFromQuaternion(double w, double x, double y, double z, Eigen::Matrix3d& rotation, double tolerance) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (!std::isfinite(n)) return PoseStatus::kNonFinite;
  // Norm error of q maps to about twice that error in RᵀR − I.
  if (std::abs(n - 1.0) * 2.0 > tolerance) return PoseStatus::kZeroQuaternion;
  rotation = Eigen::Quaterniond(w / n, x / n, y / n, z / n).toRotationMatrix();
  return PoseStatus::kOk;
}

double rotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // Robust form: angle from the axis-angle of aᵀb (acos of the trace loses
  // precision near 0 and π).
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(a.transpose() * b));
  return std::abs(aa.angle());
}

}  // namespace pivotal
