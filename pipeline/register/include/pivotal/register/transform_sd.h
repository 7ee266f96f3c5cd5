#pragma once
// The 1σ of a registration's transform per axis, as registration.json's
// transform_sd reports it and the HTML report shows it.

#include <Eigen/Core>

#include "pivotal/register/register_run.h"

namespace pivotal::pipeline {

struct TransformSd {
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();    ///< about x, y, z
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();  ///< along x, y, z, at the reference frame's origin
};

/// From the run's covariance (of a solved run; an unsolved one has none).
TransformSd transformSd(const RegisterRun& run);

}  // namespace pivotal::pipeline
