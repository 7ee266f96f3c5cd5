#pragma once
// Helpers for the calibration tests: matchers that fail on NaN and dense
// reference solutions.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "pivotal/cal/pivot.h"

namespace pivotal::test {

/// |a − b| ≤ tol with NaN failing (a plain EXPECT_NEAR on a norm would pass NaN < tol? no: but
/// keep one place that says so).
inline ::testing::AssertionResult vectorNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol) {
  const double d = (a - b).norm();
  if (a.allFinite() && b.allFinite() && d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "|(" << a.transpose() << ") - (" << b.transpose() << ")| = " << d << " > "
                                       << tol;
}

/// Dense reference: the stacked system X b = Y solved by column-pivoting QR.
inline Eigen::Matrix<double, 6, 1> denseLsq(const std::vector<cal::PivotSample>& samples) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  Eigen::MatrixXd x(3 * n, 6);
  Eigen::VectorXd y(3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& s = samples[static_cast<std::size_t>(i)];
    x.block<3, 3>(3 * i, 0) = Eigen::Matrix3d::Identity();
    x.block<3, 3>(3 * i, 3) = -s.rotation;
    y.segment<3>(3 * i) = s.position;
  }
  return x.colPivHouseholderQr().solve(y);
}

}  // namespace pivotal::test
