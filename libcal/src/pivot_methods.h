#pragma once
// The solvers behind calibratePivot (internal to libcal).

#include <optional>
#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/pivot_quality.h"

namespace pivotal::cal::detail {

/// The poses a fit may use: status OK, finite, and a rotation within the
/// orthonormality tolerance (re-orthonormalized). `status` (resized by the
/// caller to the samples) says why each other one was not; a pose equal bit
/// for bit to the usable one before it is kRepeated and counted in `repeated`.
struct UsablePoses {
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::size_t> origin;  // index in the samples
  [[nodiscard]] std::size_t size() const { return rotations.size(); }
  [[nodiscard]] SampleArrays arrays() const { return {rotations.data(), positions.data(), rotations.size()}; }
};
UsablePoses usablePoses(const std::vector<PivotSample>& samples, double orthonormal_tolerance,
                        std::vector<PoseStatus>& status, std::size_t& repeated);

/// Two-step: (R_i − R_j) p = x_j − x_i over pairs half the recording apart,
/// then q = mean(x_i + R_i p).
std::optional<PivotFit> twoStepFit(const SampleArrays& s);

/// Sphere: the sensor positions lie on a sphere about q of radius |p|. An
/// algebraic fit (centred) refined by Gauss–Newton on the geometric distance,
/// then p = mean(R_iᵀ(q − x_i)).
std::optional<PivotFit> sphereFit(const SampleArrays& s);

struct RobustFit {
  PivotFit fit;
  std::vector<char> inlier;
  double threshold_mm = 0.0;
  double scale_mm = 0.0;
  std::string failure;  ///< non-empty when no consensus was found
};

/// LMedS (or MSAC when a threshold is given) over minimal 3-pose sets, then
/// least squares on the inliers, re-estimating the scale until the inlier set
/// settles.
RobustFit robustFit(const SampleArrays& s, const PivotOptions& options);

}  // namespace pivotal::cal::detail
