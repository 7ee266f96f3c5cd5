#pragma once
// Internal: the statistics of one landmark from its frames.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pivotal/digitize/digitize.h"

namespace pivotal::pipeline::detail {

/// One usable frame of a landmark session.
struct TipSample {
  std::int64_t index = 0;
  double t = 0.0;
  Eigen::Vector3d g = Eigen::Vector3d::Zero();             ///< tip point, Eq. 1
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< frame_from_tool rotation
  std::int64_t press = -1;                                 ///< trigger press this frame belongs to, -1 released
};

/// Largest rotation of samples [begin, end) away from the first [deg].
double pivotRangeDeg(const std::vector<TipSample>& s, std::size_t begin, std::size_t end);

/// Fills position, spread, uncertainty, frame range and pivot range of `out`
/// from samples [begin, end) (at least 2). Confidence is set by the caller.
void landmarkStatistics(const std::vector<TipSample>& s, std::size_t begin, std::size_t end,
                        const Eigen::Matrix3d& tip_offset_covariance_mm2, double outlier_factor, Landmark& out);

}  // namespace pivotal::pipeline::detail
