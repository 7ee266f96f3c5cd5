#pragma once
// Shared by the registration tests: the error of an estimated transform in
// the parameters its covariance is reported in.

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>

#include "io_test_util.h"

namespace pivotal::test {

/// [ω; δt]: R_est = exp([ω]×) R_true (rotation in model axes, rad) and
/// δt = t_est − t_true (mm), as LandmarkRegistrationResult::covariance.
inline Eigen::Matrix<double, 6, 1> transformError(const Eigen::Matrix4d& est, const Eigen::Matrix4d& truth) {
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(est.topLeftCorner<3, 3>() * truth.topLeftCorner<3, 3>().transpose()));
  Eigen::Matrix<double, 6, 1> e;
  e << aa.angle() * aa.axis(), est.block<3, 1>(0, 3) - truth.block<3, 1>(0, 3);
  return e;
}

/// A 4x4 matrix from JSON rows.
inline Eigen::Matrix4d matrixOf(const nlohmann::json& rows) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      m(r, c) = rows.at(static_cast<std::size_t>(r)).at(static_cast<std::size_t>(c)).get<double>();
  return m;
}

/// A tool file at `path` with the simulator's true tip offset and radius
/// (and an isotropic tip offset covariance of `tip_sd_mm` RMS 3D).
inline std::string writeTruthToolFile(const nlohmann::json& truth, const std::string& path, double tip_sd_mm = 0.0) {
  nlohmann::json t;
  t["tool"] = "Stylus";
  t["tip_offset_mm"] = truth["tip_offset_mm"];
  t["tip_radius_mm"] = truth["tip_radius_mm"];
  t["solved"] = true;
  t["passed"] = true;
  const double v = tip_sd_mm * tip_sd_mm / 3.0;
  t["tip_offset_covariance_mm2"] = nlohmann::json::array(
      {nlohmann::json::array({v, 0, 0}), nlohmann::json::array({0, v, 0}), nlohmann::json::array({0, 0, v})});
  writeFile(path, t.dump());
  return path;
}

}  // namespace pivotal::test
