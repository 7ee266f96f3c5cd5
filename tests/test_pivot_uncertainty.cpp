// The reported uncertainty is honest: over seeded simulations with position
// AND orientation noise, the normalized estimation error squared of p,
// eᵀ Σ⁻¹ e, averages its expectation 3(n−6)/(n−8) (σ² estimated from n poses).
// The plain σ²(XᵀX)⁻¹ fails the same check, which is what the test is for.
#include <gtest/gtest.h>

#include "pivot_test_util.h"
#include "pivotal/cal/simulate.h"
#include "test_util.h"

namespace pc = pivotal::cal;

namespace {

struct Nees {
  double sandwich = 0.0;
  double isotropic = 0.0;
  Eigen::Vector3d per_direction = Eigen::Vector3d::Zero();  // shaft, two perpendiculars
};

Nees meanNees(pc::PivotMethod method, int n, double outliers, int trials) {
  Nees out;
  for (int t = 0; t < trials; ++t) {
    pc::PivotSimOptions o;
    o.samples = n;
    o.seed = 5000 + static_cast<std::uint64_t>(t);
    o.position_noise_mm = 0.05;
    o.orientation_noise_deg = 0.2;  // 0.55 mm at the tip, perpendicular to the shaft
    o.outlier_fraction = outliers;
    const auto sim = pc::simulatePivot(o);
    pc::PivotOptions po;
    po.method = method;
    const auto r = pc::calibratePivot(sim.samples, po);
    EXPECT_TRUE(r.solved);
    const Eigen::Vector3d e = r.tip_offset_mm - sim.tip_offset_mm;
    const Eigen::Matrix3d c = r.covariance.bottomRightCorner<3, 3>();
    const Eigen::Matrix3d ci = r.covariance_isotropic.bottomRightCorner<3, 3>();
    out.sandwich += e.dot(c.ldlt().solve(e));
    out.isotropic += e.dot(ci.ldlt().solve(e));
    const Eigen::Vector3d shaft = sim.tip_offset_mm.normalized();
    const Eigen::Vector3d a = shaft.unitOrthogonal();
    const Eigen::Vector3d dirs[3] = {shaft, a, shaft.cross(a)};
    for (int k = 0; k < 3; ++k) out.per_direction(k) += std::pow(dirs[k].dot(e), 2) / dirs[k].dot(c * dirs[k]);
  }
  out.sandwich /= trials;
  out.isotropic /= trials;
  out.per_direction /= trials;
  return out;
}

TEST(PivotUncertainty, LeastSquaresCovarianceIsHonest) {
  const int n = 100;
  const int trials = pivotal::test::scaled(400, 300);
  const double expected = 3.0 * (n - 6) / (n - 8);
  const Nees nees = meanNees(pc::PivotMethod::kLeastSquares, n, 0.0, trials);
  // Mean of ~χ²₃ over ≥300 trials has σ ≈ 0.14; 0.3 is about 2σ of that and
  // 10 % of the value.
  EXPECT_NEAR(nees.sandwich, expected, 0.3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(nees.per_direction(k), 1.0, 0.25) << "direction " << k;
  // The pooled isotropic estimate is off by more than the tolerance.
  EXPECT_GT(std::abs(nees.isotropic - expected), 0.3) << "isotropic NEES " << nees.isotropic;
}

TEST(PivotUncertainty, RobustCovarianceIsHonestWithOutliers) {
  const int n = 150;
  const int trials = pivotal::test::scaled(300, 200);
  const Nees nees = meanNees(pc::PivotMethod::kRobust, n, 0.3, trials);
  const double used = n * 0.7;
  EXPECT_NEAR(nees.sandwich, 3.0 * (used - 6) / (used - 8), 0.35);
}

TEST(PivotUncertainty, SigmaMatchesSpreadOfEstimates) {
  // The reported σ of p agrees with the empirical spread over seeds, per axis.
  const int trials = pivotal::test::scaled(300, 200);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero(), sd = Eigen::Vector3d::Zero();
  for (int t = 0; t < trials; ++t) {
    pc::PivotSimOptions o;
    o.seed = 9000 + static_cast<std::uint64_t>(t);
    o.position_noise_mm = 0.1;
    o.orientation_noise_deg = 0.15;
    const auto sim = pc::simulatePivot(o);
    pc::PivotOptions po;
    po.method = pc::PivotMethod::kLeastSquares;
    const auto r = pc::calibratePivot(sim.samples, po);
    const Eigen::Vector3d e = r.tip_offset_mm - sim.tip_offset_mm;
    sum += e;
    sum2 += e.cwiseProduct(e);
    sd += r.tip_offset_sd_mm;
  }
  const Eigen::Vector3d emp = (sum2 / trials).cwiseSqrt();
  const Eigen::Vector3d rep = sd / trials;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(emp(k) / rep(k), 1.0, 0.15) << "axis " << k;
}

}  // namespace
