// Robust mean, spread and uncertainty of one landmark (docs/methods.md, "Digitized landmarks").

#include "landmark_stats.h"

#include <algorithm>
#include <cmath>

#include "pivotal/cal/numbers.h"
#include "pivotal/cal/pose.h"

namespace pivotal::pipeline::detail {
namespace {

double median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

double pivotRangeDeg(const std::vector<TipSample>& s, std::size_t begin, std::size_t end) {
  // The largest rotation away from the first pose: at least half the largest
  // pairwise rotation, and one pass.
  double best = 0.0;
  for (std::size_t k = begin + 1; k < end; ++k) best = std::max(best, rotationAngle(s[begin].rotation, s[k].rotation));
  return best * 180.0 / kPi;
}

void landmarkStatistics(const std::vector<TipSample>& s, std::size_t begin, std::size_t end,
                        const Eigen::Matrix3d& tip_offset_covariance_mm2, double outlier_factor, Landmark& out) {
  const std::size_t n = end - begin;
  // Coordinate-wise median, then the mean of the points within
  // outlier_factor × the median distance from it: a slip or a glitch inside
  // a dwell does not drag the position.
  Eigen::Vector3d med;
  std::vector<double> c(n);
  for (Eigen::Index axis = 0; axis < 3; ++axis) {
    for (std::size_t k = 0; k < n; ++k) c[k] = s[begin + k].g[axis];
    med[axis] = median(c);
  }
  for (std::size_t k = 0; k < n; ++k) c[k] = (s[begin + k].g - med).norm();
  const double cut = std::max(outlier_factor * median(c), 1e-6);
  std::vector<std::size_t> kept;
  kept.reserve(n);
  for (std::size_t k = 0; k < n; ++k)
    if (c[k] <= cut) kept.push_back(begin + k);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d mean_rotation = Eigen::Matrix3d::Zero();
  for (std::size_t k : kept) {
    mean += s[k].g;
    mean_rotation += s[k].rotation;
  }
  const double m = static_cast<double>(kept.size());
  mean /= m;
  mean_rotation /= m;

  double sum2 = 0.0, worst = 0.0;
  for (std::size_t k = begin; k < end; ++k) {
    const double d = (s[k].g - mean).norm();
    sum2 += d * d;
    worst = std::max(worst, d);
  }
  // Random part: the kept points' covariance over the effective number of
  // independent samples. Tracker noise is correlated from frame to frame,
  // so n is reduced by the lag-1 autocorrelation ρ of the residuals (AR(1):
  // n_eff = n (1 − ρ)/(1 + ρ)).
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double lag0 = 0.0, lag1 = 0.0;
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const Eigen::Vector3d e = s[kept[i]].g - mean;
    cov += e * e.transpose();
    lag0 += e.squaredNorm();
    if (i + 1 < kept.size()) lag1 += e.dot(s[kept[i + 1]].g - mean);
  }
  cov /= std::max(m - 1.0, 1.0);
  const double rho = lag0 > 0.0 ? std::clamp(lag1 / lag0, 0.0, 0.99) : 0.0;
  const double n_eff = std::clamp(m * (1.0 - rho) / (1.0 + rho), 1.0, m);
  const Eigen::Matrix3d random = cov / n_eff;
  // Systematic part: an error δp of the tip offset moves the mean by
  // mean(R_k) δp, so its covariance is R̄ Σ_p R̄ᵀ with R̄ the plain mean of the
  // rotation matrices. It is shared by every landmark of the session.
  const Eigen::Matrix3d systematic = mean_rotation * tip_offset_covariance_mm2 * mean_rotation.transpose();

  out.position_mm = mean;
  out.spread_rms_mm = std::sqrt(sum2 / static_cast<double>(n));
  out.spread_max_mm = worst;
  out.systematic_covariance_mm2 = systematic;
  out.covariance_mm2 = systematic + random;
  out.systematic_uncertainty_mm = std::sqrt(std::max(systematic.trace(), 0.0));
  out.random_uncertainty_mm = std::sqrt(std::max(random.trace(), 0.0));
  out.uncertainty_mm = std::sqrt(std::max(out.covariance_mm2.trace(), 0.0));
  out.effective_samples = n_eff;
  out.pivot_deg = pivotRangeDeg(s, begin, end);
  out.frame_first = s[begin].index;
  out.frame_last = s[end - 1].index;
  out.frame_count = static_cast<std::int64_t>(n);
  out.frames_rejected = static_cast<std::int64_t>(n - kept.size());
  out.t_start_s = s[begin].t;
  out.t_end_s = s[end - 1].t;
}

}  // namespace pivotal::pipeline::detail
