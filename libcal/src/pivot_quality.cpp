#include "pivotal/cal/pivot_quality.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "pivotal/cal/numbers.h"

namespace pivotal::cal {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

bool selected(const char* mask, std::size_t i) { return mask == nullptr || mask[i] != 0; }

// Inverse of an SPD matrix through its eigendecomposition (singular values are
// already excluded by the caller's coverage check; tiny ones clamp).
Matrix6d spdInverse(const Matrix6d& m) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(m);
  Eigen::Matrix<double, 6, 1> inv = eig.eigenvalues();
  const double floor = inv.maxCoeff() * 1e-15;
  for (int k = 0; k < 6; ++k) inv(k) = inv(k) > floor ? 1.0 / inv(k) : 0.0;
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

void residualDistances(const SampleArrays& s, const PivotFit& fit, std::vector<double>& out) {
  out.resize(s.count);
  for (std::size_t i = 0; i < s.count; ++i)
    out[i] = (s.positions[i] + s.rotations[i] * fit.tip_offset - fit.pivot_point).norm();
}

PivotCovariance pivotCovariance(const SampleArrays& s, const char* mask, const PivotFit& fit) {
  PivotCovariance out;
  std::size_t n = 0;
  Eigen::Matrix3d sum_r = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d sum_ss = Eigen::Matrix3d::Zero();
  double sum_rr = 0.0;
  for (std::size_t i = 0; i < s.count; ++i) {
    if (!selected(mask, i)) continue;
    const Eigen::Matrix3d& r = s.rotations[i];
    const Eigen::Vector3d res = s.positions[i] + r * fit.tip_offset - fit.pivot_point;
    const Eigen::Vector3d in_sensor = r.transpose() * res;
    sum_ss.noalias() += in_sensor * in_sensor.transpose();
    sum_rr += res.squaredNorm();
    sum_r += r;
    ++n;
  }
  if (n < 3) return out;
  const double nd = static_cast<double>(n);
  // 3n observations, 6 parameters: divisors (n − 2) per sensor axis and 3n − 6 pooled.
  out.residual_sensor = sum_ss / (nd - 2.0);
  const Eigen::Matrix3d& sm = out.residual_sensor;

  Matrix6d xtx;
  xtx << nd * Eigen::Matrix3d::Identity(), -sum_r, -sum_r.transpose(), nd * Eigen::Matrix3d::Identity();
  const Matrix6d xtx_inv = spdInverse(xtx);

  Eigen::Matrix3d sum_rsrt = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < s.count; ++i) {
    if (!selected(mask, i)) continue;
    sum_rsrt.noalias() += s.rotations[i] * sm * s.rotations[i].transpose();
  }
  Matrix6d meat;
  meat << sum_rsrt, -sum_r * sm, -sm * sum_r.transpose(), nd * sm;
  out.sandwich = xtx_inv * meat * xtx_inv;
  out.sandwich = 0.5 * (out.sandwich + out.sandwich.transpose()).eval();
  out.isotropic = (sum_rr / (3.0 * nd - 6.0)) * xtx_inv;
  return out;
}

double designConditionNumber(const PivotAccumulator& sums) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sums.meanRotation());
  const double s_max = std::min(svd.singularValues()(0), 1.0);
  if (s_max >= 1.0) return std::numeric_limits<double>::infinity();
  return std::sqrt((1.0 + s_max) / (1.0 - s_max));
}

Eigen::Vector3d coverageDegrees(const Eigen::Vector3d& eigenvalues, std::size_t n) {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  if (n == 0) return out;
  for (int k = 0; k < 3; ++k) {
    const double chord = std::sqrt(std::max(eigenvalues(k), 0.0) / static_cast<double>(n));
    const double theta = 2.0 * std::asin(std::min(1.0, chord / 2.0));
    out(k) = 2.0 * std::sqrt(3.0) * theta * 180.0 / kPi;
  }
  return out;
}

double rotationSpanDegrees(const SampleArrays& s, const char* mask) {
  std::vector<Eigen::Quaterniond> q;
  q.reserve(s.count);
  for (std::size_t i = 0; i < s.count; ++i)
    if (selected(mask, i)) q.emplace_back(s.rotations[i]);
  if (q.size() < 2) return 0.0;
  // The angle between two rotations is 2 acos|q_a · q_b|: the largest angle is
  // the smallest |dot|.
  double min_dot = 1.0;
  if (q.size() <= 3000) {
    for (std::size_t a = 0; a < q.size(); ++a)
      for (std::size_t b = a + 1; b < q.size(); ++b) min_dot = std::min(min_dot, std::abs(q[a].dot(q[b])));
  } else {
    std::size_t from = 0;
    for (int round = 0; round < 4; ++round) {
      std::size_t far = from;
      double far_dot = 1.0;
      for (std::size_t b = 0; b < q.size(); ++b) {
        const double d = std::abs(q[from].dot(q[b]));
        if (d < far_dot) {
          far_dot = d;
          far = b;
        }
      }
      min_dot = std::min(min_dot, far_dot);
      from = far;
    }
  }
  return 2.0 * std::acos(std::min(1.0, min_dot)) * 180.0 / kPi;
}

SlipCheck slipCheck(const SampleArrays& s, const char* mask, const PivotFit& fit, const PivotOptions& options) {
  SlipCheck out;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < s.count; ++i)
    if (selected(mask, i)) used.push_back(i);
  constexpr std::size_t kMinPerChunk = 10;
  const std::size_t chunks =
      std::min<std::size_t>(static_cast<std::size_t>(std::max(options.slip_chunks, 0)), used.size() / kMinPerChunk);
  if (chunks < 2) return out;
  out.chunks = static_cast<int>(chunks);
  for (std::size_t k = 0; k < chunks; ++k) {
    const std::size_t begin = used.size() * k / chunks;
    const std::size_t end = used.size() * (k + 1) / chunks;
    // Chunk mean and scatter of the tip point g = x + R p, with p from the whole fit.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    std::size_t m = 0;
    for (std::size_t j = begin; j < end; ++j) {
      const std::size_t i = used[j];
      const Eigen::Vector3d g = s.positions[i] + s.rotations[i] * fit.tip_offset;
      ++m;
      const Eigen::Vector3d d = g - mean;
      mean += d / static_cast<double>(m);
      scatter.noalias() += d * (g - mean).transpose();
    }
    const Eigen::Vector3d shift = mean - fit.pivot_point;
    const double shift_mm = shift.norm();
    double sigma = 0.0;
    if (shift_mm > 0.0) {
      const Eigen::Vector3d u = shift / shift_mm;
      sigma = std::sqrt(std::max(0.0, u.dot(scatter * u)) / static_cast<double>(m * (m - 1)));
    }
    out.pivot_points.push_back(mean);
    out.shift_mm.push_back(shift_mm);
    out.shift_sigma.push_back(sigma > 0.0 ? shift_mm / sigma : 0.0);
    out.max_shift_mm = std::max(out.max_shift_mm, shift_mm);
    if (shift_mm > options.slip_tolerance_mm && (sigma == 0.0 || shift_mm > 4.0 * sigma)) out.slipped = true;
  }
  return out;
}

}  // namespace pivotal::cal
