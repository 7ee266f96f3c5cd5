#pragma once
// Shared by the registration tests: the error of an estimated transform in
// the parameters its covariance is reported in.

#include <Eigen/Geometry>

namespace pivotal::test {

/// [ω; δt]: R_est = exp([ω]×) R_true (rotation in model axes, rad) and
/// δt = t_est − t_true (mm), as LandmarkRegistrationResult::covariance.
inline Eigen::Matrix<double, 6, 1> transformError(const Eigen::Matrix4d& est, const Eigen::Matrix4d& truth) {
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(est.topLeftCorner<3, 3>() * truth.topLeftCorner<3, 3>().transpose()));
  Eigen::Matrix<double, 6, 1> e;
  e << aa.angle() * aa.axis(), est.block<3, 1>(0, 3) - truth.block<3, 1>(0, 3);
  return e;
}

}  // namespace pivotal::test
