#pragma once
// Quality measures of a pivot fit (seed step 6): residuals, uncertainty,
// conditioning, rotation coverage and the slip check. They work on contiguous
// arrays of the usable samples; `mask` (when non-null) selects the samples
// that were used in the fit.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/pivot_lsq.h"

namespace pivotal::cal {

struct PivotFit {
  Eigen::Vector3d tip_offset = Eigen::Vector3d::Zero();   ///< p [mm]
  Eigen::Vector3d pivot_point = Eigen::Vector3d::Zero();  ///< q [mm]
};

struct SampleArrays {
  const Eigen::Matrix3d* rotations = nullptr;
  const Eigen::Vector3d* positions = nullptr;
  std::size_t count = 0;
};

/// |x_i + R_i p − q| for every sample, into `out` (resized).
void residualDistances(const SampleArrays& s, const PivotFit& fit, std::vector<double>& out);

/// Covariance of b = [q; p].
///
/// The residual r_i = x_i + R_i p − q carries position noise δx_i and
/// orientation noise R_i(δω_i × p); the second acts perpendicular to the shaft
/// in the sensor frame, so one pooled σ² is wrong. We estimate the
/// sensor-frame residual covariance S = Σ R_iᵀ r_i r_iᵀ R_i / (n − 2) (constant
/// in the sensor frame under the model δx isotropic, δω isotropic) and form
/// the sandwich (XᵀX)⁻¹ [Σ X_iᵀ R_i S R_iᵀ X_i] (XᵀX)⁻¹ with X_i = [I −R_i].
struct PivotCovariance {
  Eigen::Matrix<double, 6, 6> sandwich = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> isotropic = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix3d residual_sensor = Eigen::Matrix3d::Zero();  ///< S
};
PivotCovariance pivotCovariance(const SampleArrays& s, const char* mask, const PivotFit& fit);

/// cond₂(X) = sqrt((1 + s_max)/(1 − s_max)), s_max the largest singular value
/// of R̄ (the eigenvalues of XᵀX/n are 1 ± s_k).
double designConditionNumber(const PivotAccumulator& sums);

/// Coverage per eigenvalue λ of A over n samples: the RMS rotation seen by that
/// direction, θ = 2 asin(√(λ/n)/2), reported as the full span 2√3·θ of a
/// uniform tilt with the same spread.
Eigen::Vector3d coverageDegrees(const Eigen::Vector3d& eigenvalues, std::size_t n);

/// Largest rotation between two selected samples [deg]: exact up to 3000
/// samples, a repeated farthest-point search beyond (a lower bound that is
/// exact for cone-shaped pivoting).
double rotationSpanDegrees(const SampleArrays& s, const char* mask);

/// Compares the mean tip point g = x + R p of time-ordered chunks with q.
SlipCheck slipCheck(const SampleArrays& s, const char* mask, const PivotFit& fit, const PivotOptions& options);

}  // namespace pivotal::cal
