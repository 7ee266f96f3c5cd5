#pragma once
// One-step algebraic least squares for pivot calibration, streamed in O(n).
//
// Each sample i gives x_i + R_i p = q (Eq. 1–2), stacked as X b = Y with
// X_i = [I3  −R_i], b = [q; p] (Eq. 3–5). The normal equations (Eq. 6–7) have
// the block structure XᵀX = [[nI, −ΣR], [−ΣRᵀ, nI]]; eliminating q = x̄ + R̄ p
// leaves the 3×3 system
//
//     A p = −C,   A = Σ(R_i − R̄)ᵀ(R_i − R̄),   C = Σ(R_i − R̄)ᵀ(x_i − x̄),
//
// so only centred sums are needed. Trackers sit ~1000 mm from the origin, so
// raw sums of x would cancel: positions are accumulated relative to the first
// sample's position (an assumed mean; the sums then stay the size of the pivot
// sphere). For rotations RᵢᵀRᵢ = I, so A = n(I − R̄ᵀR̄) needs only ΣR, and
// C = ΣRᵢᵀ(xᵢ − s) − n R̄ᵀ(x̄ − s). That is 21 flops per sample, and partial
// sums merge exactly, which lets large inputs run in parallel.

#include <Eigen/Core>
#include <cstddef>
#include <optional>

namespace pivotal::cal {

/// Centred sums of the one-step problem.
class PivotAccumulator {
 public:
  /// Precondition: `rotation` is orthonormal (pivotal::sanitizeRotation).
  void add(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& position) {
    if (n_ == 0) shift_ = position;
    ++n_;
    const Eigen::Vector3d d = position - shift_;
    sum_r_ += rotation;
    sum_d_ += d;
    sum_rtd_.noalias() += rotation.transpose() * d;
  }
  /// Combines the sums of a disjoint set of samples (Chan et al. pairwise update).
  void merge(const PivotAccumulator& other);

  [[nodiscard]] std::size_t count() const { return n_; }
  [[nodiscard]] Eigen::Matrix3d meanRotation() const;
  [[nodiscard]] Eigen::Vector3d meanPosition() const;
  /// A = Σ(R_i − R̄)ᵀ(R_i − R̄) = n(I − R̄ᵀR̄): its eigenvalues say how well
  /// each direction of p (sensor frame) is observed.
  [[nodiscard]] Eigen::Matrix3d coverageMatrix() const;
  /// C = Σ(R_i − R̄)ᵀ(x_i − x̄).
  [[nodiscard]] Eigen::Vector3d crossMoment() const;

 private:
  std::size_t n_ = 0;
  Eigen::Vector3d shift_ = Eigen::Vector3d::Zero();    ///< s, the first position
  Eigen::Matrix3d sum_r_ = Eigen::Matrix3d::Zero();    ///< ΣR
  Eigen::Vector3d sum_d_ = Eigen::Vector3d::Zero();    ///< Σ(x − s)
  Eigen::Vector3d sum_rtd_ = Eigen::Vector3d::Zero();  ///< ΣRᵀ(x − s)
};

/// The solution of A p = −C with the spectrum of A.
struct LsqSolution {
  Eigen::Vector3d tip_offset = Eigen::Vector3d::Zero();               ///< p, sensor frame [mm]
  Eigen::Vector3d pivot_point = Eigen::Vector3d::Zero();              ///< q, tracker frame [mm]
  Eigen::Vector3d coverage_eigenvalues = Eigen::Vector3d::Zero();     ///< of A, ascending
  Eigen::Matrix3d coverage_directions = Eigen::Matrix3d::Identity();  ///< columns: eigenvectors
};

/// Solves through the symmetric eigendecomposition of A (never inverting a
/// singular matrix): nullopt when fewer than 3 samples or when the smallest
/// eigenvalue is below `min_relative_eigenvalue` × the largest (or zero).
std::optional<LsqSolution> solve(const PivotAccumulator& sums, double min_relative_eigenvalue = 1e-12);

/// Accumulates samples [begin, end) of parallel arrays, in parallel for large
/// ranges. `mask`, when non-null, selects samples with mask[i] != 0.
PivotAccumulator accumulate(const Eigen::Matrix3d* rotations, const Eigen::Vector3d* positions, std::size_t count,
                            const char* mask = nullptr);

}  // namespace pivotal::cal
