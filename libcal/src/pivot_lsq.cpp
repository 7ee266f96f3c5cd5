#include "pivotal/cal/pivot_lsq.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <thread>
#include <vector>

namespace pivotal::cal {

void PivotAccumulator::merge(const PivotAccumulator& other) {
  if (other.n_ == 0) return;
  if (n_ == 0) {
    *this = other;
    return;
  }
  // Re-base the other's sums on this shift: x − s = (x − s_o) + (s_o − s).
  const Eigen::Vector3d delta = other.shift_ - shift_;
  sum_rtd_ += other.sum_rtd_ + other.sum_r_.transpose() * delta;
  sum_d_ += other.sum_d_ + static_cast<double>(other.n_) * delta;
  sum_r_ += other.sum_r_;
  n_ += other.n_;
}

Eigen::Matrix3d PivotAccumulator::meanRotation() const {
  return n_ == 0 ? Eigen::Matrix3d::Zero() : Eigen::Matrix3d(sum_r_ / static_cast<double>(n_));
}

Eigen::Vector3d PivotAccumulator::meanPosition() const {
  return n_ == 0 ? shift_ : Eigen::Vector3d(shift_ + sum_d_ / static_cast<double>(n_));
}

Eigen::Matrix3d PivotAccumulator::coverageMatrix() const {
  if (n_ == 0) return Eigen::Matrix3d::Zero();
  const double n = static_cast<double>(n_);
  Eigen::Matrix3d a = n * Eigen::Matrix3d::Identity() - sum_r_.transpose() * sum_r_ / n;
  return 0.5 * (a + a.transpose());
}

Eigen::Vector3d PivotAccumulator::crossMoment() const {
  if (n_ == 0) return Eigen::Vector3d::Zero();
  return sum_rtd_ - sum_r_.transpose() * sum_d_ / static_cast<double>(n_);
}

std::optional<LsqSolution> solve(const PivotAccumulator& sums, double min_relative_eigenvalue) {
  if (sums.count() < 3) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(sums.coverageMatrix());
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
  if (!(lambda(2) > 0.0) || !(lambda(0) > min_relative_eigenvalue * lambda(2))) return std::nullopt;
  const Eigen::Matrix3d& v = eig.eigenvectors();
  LsqSolution out;
  // p = −A⁻¹ C through the eigenbasis.
  out.tip_offset = -(v * ((v.transpose() * sums.crossMoment()).cwiseQuotient(lambda)));
  out.pivot_point = sums.meanPosition() + sums.meanRotation() * out.tip_offset;
  out.coverage_eigenvalues = lambda;
  out.coverage_directions = v;
  return out;
}

PivotAccumulator accumulate(const Eigen::Matrix3d* rotations, const Eigen::Vector3d* positions, std::size_t count,
                            const char* mask) {
  const auto serial = [&](std::size_t begin, std::size_t end) {
    PivotAccumulator acc;
    for (std::size_t i = begin; i < end; ++i)
      if (mask == nullptr || mask[i] != 0) acc.add(rotations[i], positions[i]);
    return acc;
  };
  // Large inputs: one contiguous block per hardware thread, merged in block
  // order, so the same input gives the same bits on any machine with the same
  // core count. libcal keeps to Eigen and the standard library.
  constexpr std::size_t kParallelFrom = 65536;
  const std::size_t threads = std::min<std::size_t>(std::max(1u, std::thread::hardware_concurrency()), 8);
  if (count < kParallelFrom || threads < 2) return serial(0, count);
  std::vector<PivotAccumulator> parts(threads);
  std::vector<std::thread> workers;
  workers.reserve(threads - 1);
  for (std::size_t t = 1; t < threads; ++t)
    workers.emplace_back([&, t] { parts[t] = serial(count * t / threads, count * (t + 1) / threads); });
  parts[0] = serial(0, count / threads);
  for (auto& w : workers) w.join();
  for (std::size_t t = 1; t < threads; ++t) parts[0].merge(parts[t]);
  return parts[0];
}

}  // namespace pivotal::cal
