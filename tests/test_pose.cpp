#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pivotal/cal/pose.h"

using pivotal::PoseStatus;

namespace {

Eigen::Matrix3d someRotation() {
  return Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
}

TEST(Pose, ExactRotationPassesUnchanged) {
  Eigen::Matrix3d r = someRotation();
  const Eigen::Matrix3d before = r;
  double err = -1;
  EXPECT_EQ(pivotal::sanitizeRotation(r, pivotal::kOrthonormalTolerance, &err), PoseStatus::kOk);
  EXPECT_LT(err, 1e-14);
  EXPECT_TRUE(r.isApprox(before, 1e-15));
}

TEST(Pose, SixDigitRotationIsReorthonormalized) {
  Eigen::Matrix3d r = someRotation();
  // What a file with 6 significant digits holds.
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = std::round(r(i / 3, i % 3) * 1e4) / 1e4 + 3e-5;
  EXPECT_EQ(pivotal::sanitizeRotation(r), PoseStatus::kOk);
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
  EXPECT_LT((r - someRotation()).cwiseAbs().maxCoeff(), 2e-4);
}

TEST(Pose, FarFromOrthonormalIsFlagged) {
  Eigen::Matrix3d r = someRotation() * 1.01;
  EXPECT_EQ(pivotal::sanitizeRotation(r), PoseStatus::kNotOrthonormal);
}

TEST(Pose, ReflectionIsFlagged) {
  Eigen::Matrix3d r = someRotation();
  r.col(0) *= -1.0;
  EXPECT_EQ(pivotal::sanitizeRotation(r), PoseStatus::kNotOrthonormal);
}

TEST(Pose, NaNIsFlagged) {
  Eigen::Matrix3d r = someRotation();
  r(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(pivotal::sanitizeRotation(r), PoseStatus::kNonFinite);
  pivotal::Pose p = pivotal::Pose::Identity();
  p.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(pivotal::sanitizePose(p), PoseStatus::kNonFinite);
}

TEST(Pose, QuaternionOfZeroLengthIsRefused) {
  Eigen::Matrix3d r;
  EXPECT_EQ(pivotal::rotationFromQuaternion(0, 0, 0, 0, r), PoseStatus::kZeroQuaternion);
  EXPECT_EQ(pivotal::rotationFromQuaternion(0.5, 0.5, 0.5, 0.4, r), PoseStatus::kZeroQuaternion);
  EXPECT_EQ(pivotal::rotationFromQuaternion(std::nan(""), 0, 0, 1, r), PoseStatus::kNonFinite);
}

TEST(Pose, QuaternionNearUnitIsNormalized) {
  Eigen::Matrix3d r;
  // w ≈ 0: a rotation by π, the case where sign and precision go wrong.
  ASSERT_EQ(pivotal::rotationFromQuaternion(1e-7, 0.0, 0.0, 1.0000004, r), PoseStatus::kOk);
  EXPECT_NEAR(r(0, 0), -1.0, 1e-9);
  EXPECT_NEAR(r(2, 2), 1.0, 1e-9);
}

TEST(Pose, RotationAngleNearZeroAndPi) {
  const Eigen::Matrix3d a = someRotation();
  const Eigen::Matrix3d tiny = a * Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(pivotal::rotationAngle(a, tiny), 1e-9, 1e-12);
  const Eigen::Matrix3d half = a * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR(pivotal::rotationAngle(a, half), M_PI, 1e-7);
}

}  // namespace
