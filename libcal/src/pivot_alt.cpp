#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>

#include "pivot_methods.h"

namespace pivotal::cal::detail {

std::optional<PivotFit> twoStepFit(const SampleArrays& s) {
  const std::size_t n = s.count;
  if (n < 3) return std::nullopt;
  // Pairs half the recording apart see the widest rotation differences of a
  // sweep; neighbouring poses would give near-zero R_i − R_j.
  const std::size_t half = n / 2;
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i + half < n; ++i) {
    const std::size_t j = i + half;
    const Eigen::Matrix3d d = s.rotations[i] - s.rotations[j];
    normal.noalias() += d.transpose() * d;
    rhs.noalias() += d.transpose() * (s.positions[j] - s.positions[i]);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(normal);
  const Eigen::Vector3d lambda = eig.eigenvalues();
  if (!(lambda(0) > 1e-12 * lambda(2))) return std::nullopt;
  PivotFit fit;
  fit.tip_offset = eig.eigenvectors() * ((eig.eigenvectors().transpose() * rhs).cwiseQuotient(lambda));
  // q as the mean tip point, centred on the first position for precision.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) sum += s.positions[i] - s.positions[0] + s.rotations[i] * fit.tip_offset;
  fit.pivot_point = s.positions[0] + sum / static_cast<double>(n);
  return fit;
}

std::optional<PivotFit> sphereFit(const SampleArrays& s) {
  const std::size_t n = s.count;
  if (n < 4) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += s.positions[i];
  mean /= static_cast<double>(n);
  // Algebraic fit on centred points y: |y|² = 2 yᵀc + k, k = r² − |c|².
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d y = s.positions[i] - mean;
    const Eigen::Vector4d row(2.0 * y.x(), 2.0 * y.y(), 2.0 * y.z(), 1.0);
    normal.noalias() += row * row.transpose();
    rhs.noalias() += row * y.squaredNorm();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(normal);
  const Eigen::Vector4d lambda = eig.eigenvalues();
  if (!(lambda(0) > 1e-12 * lambda(3))) return std::nullopt;
  const Eigen::Vector4d sol = eig.eigenvectors() * ((eig.eigenvectors().transpose() * rhs).cwiseQuotient(lambda));
  Eigen::Vector3d c = sol.head<3>();
  double radius = std::sqrt(std::max(0.0, sol(3) + c.squaredNorm()));
  // Gauss–Newton on d_i = |y_i − c| − r.
  for (int iter = 0; iter < 20; ++iter) {
    Eigen::Matrix4d jtj = Eigen::Matrix4d::Zero();
    Eigen::Vector4d jtr = Eigen::Vector4d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d d = s.positions[i] - mean - c;
      const double len = d.norm();
      if (len <= 0.0) continue;
      Eigen::Vector4d jrow;
      jrow << -d / len, -1.0;
      const double res = len - radius;
      jtj.noalias() += jrow * jrow.transpose();
      jtr.noalias() += jrow * res;
    }
    const Eigen::Vector4d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return std::nullopt;
    c += step.head<3>();
    radius += step(3);
    if (step.norm() < 1e-12 * (1.0 + radius)) break;
  }
  PivotFit fit;
  fit.pivot_point = mean + c;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) sum += s.rotations[i].transpose() * (fit.pivot_point - s.positions[i]);
  fit.tip_offset = sum / static_cast<double>(n);
  if (!fit.tip_offset.allFinite() || !fit.pivot_point.allFinite()) return std::nullopt;
  return fit;
}

}  // namespace pivotal::cal::detail
