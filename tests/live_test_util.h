#pragma once
// What the live digitizing tests share: the tool file whose tip offset the
// poses are built with, a stroke over a surface and a pivot about a point.

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "io_test_util.h"
#include "pivotal/cal/pose.h"
#include "test_util.h"

namespace pivotal::test {

inline const Eigen::Vector3d kLiveTip(1.0, 2.0, -150.0);

/// tool.json in `dir` with the tip offset kLiveTip.
inline std::string liveToolJson(const TempDir& dir) {
  const std::string path = dir.file("tool.json");
  writeFile(path, R"({"tool": "Stylus", "tip_offset_mm": [1, 2, -150],
    "tip_offset_covariance_mm2": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]})");
  return path;
}

/// A stroke: the tip moves 1.5 mm per frame (150 mm/s at 100 Hz) while the
/// pointer turns slowly, so every pose passes the sweep filters.
inline Pose strokePose(int i) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(0.2 + 0.004 * i, Eigen::Vector3d(0.3, 0.4, 0.866).normalized()).toRotationMatrix();
  const Eigen::Vector3d tip(1000.0 + 1.5 * i, 50.0, -20.0);
  p.translation() = tip - p.linear() * kLiveTip;
  return p;
}

/// Pivoting about `tip`: the tip stays put while the pointer tilts.
inline Pose pivotPose(int i, const Eigen::Vector3d& tip) {
  Pose p = Pose::Identity();
  p.linear() = (Eigen::AngleAxisd(0.3 * std::sin(0.7 * i), Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(0.3 * std::cos(0.5 * i), Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  p.translation() = tip - p.linear() * kLiveTip;
  return p;
}

}  // namespace pivotal::test
