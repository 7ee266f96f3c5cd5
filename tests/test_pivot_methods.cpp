// Ground-truth sweeps: method × noise × outlier rate × rotation range.
#include <gtest/gtest.h>

#include <sstream>

#include "pivot_test_util.h"
#include "pivotal/cal/simulate.h"

namespace pc = pivotal::cal;
using pivotal::test::vectorNear;

namespace {

struct Case {
  pc::PivotMethod method;
  double pos_noise_mm;
  double ori_noise_deg;
  double outliers;
  double cone_deg;
};

std::string caseName(const ::testing::TestParamInfo<Case>& info) {
  const Case& c = info.param;
  std::ostringstream s;
  std::string m = pc::toString(c.method);
  for (auto& ch : m)
    if (ch == '-') ch = '_';
  s << m << "_pos" << static_cast<int>(c.pos_noise_mm * 100) << "um_ori" << static_cast<int>(c.ori_noise_deg * 100)
    << "cdeg_out" << static_cast<int>(c.outliers * 100) << "pct_cone" << static_cast<int>(c.cone_deg);
  return s.str();
}

class PivotSweep : public ::testing::TestWithParam<Case> {};

TEST_P(PivotSweep, RecoversTruth) {
  const Case c = GetParam();
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    pc::PivotSimOptions so;
    so.samples = 300;
    so.position_noise_mm = c.pos_noise_mm;
    so.orientation_noise_deg = c.ori_noise_deg;
    so.outlier_fraction = c.outliers;
    so.cone_deg = c.cone_deg;
    so.seed = seed;
    const auto sim = pc::simulatePivot(so);
    pc::PivotOptions po;
    po.method = c.method;
    po.seed = seed;
    const auto r = pc::calibratePivot(sim.samples, po);
    ASSERT_TRUE(r.solved) << r.refusal;
    if (c.pos_noise_mm == 0.0 && c.ori_noise_deg == 0.0) {
      EXPECT_TRUE(vectorNear(r.tip_offset_mm, sim.tip_offset_mm, 1e-6)) << "seed " << seed;
      EXPECT_TRUE(vectorNear(r.pivot_point_mm, sim.pivot_point_mm, 1e-6)) << "seed " << seed;
      continue;
    }
    // Within 5σ of the reported uncertainty (two-step and sphere are less
    // efficient than the formula, hence their wider band), and the reported
    // σ is not absurdly large: 0.2 mm at most at these noise levels.
    const double k = c.method == pc::PivotMethod::kLeastSquares || c.method == pc::PivotMethod::kRobust ? 5.0 : 12.0;
    const double sd = r.tip_offset_sd_mm.norm();
    EXPECT_LT(sd, 0.2);
    EXPECT_TRUE(vectorNear(r.tip_offset_mm, sim.tip_offset_mm, k * sd)) << "seed " << seed;
    EXPECT_TRUE(vectorNear(r.pivot_point_mm, sim.pivot_point_mm, k * r.pivot_point_sd_mm.norm())) << "seed " << seed;
    if (c.method == pc::PivotMethod::kRobust) {
      // Every injected outlier (≥ 5 mm off) is rejected; few inliers are lost.
      std::size_t caught = 0;
      std::size_t lost = 0;
      for (std::size_t i = 0; i < sim.samples.size(); ++i) {
        if (sim.is_outlier[i] != 0 && r.inlier[i] == 0) ++caught;
        if (sim.is_outlier[i] == 0 && r.inlier[i] == 0) ++lost;
      }
      const auto n_out = static_cast<std::size_t>(std::count(sim.is_outlier.begin(), sim.is_outlier.end(), 1));
      EXPECT_EQ(caught, n_out) << "seed " << seed;
      EXPECT_LE(lost, sim.samples.size() / 50) << "seed " << seed;
      EXPECT_TRUE(r.passed());
    }
  }
}

std::vector<Case> cases() {
  std::vector<Case> out;
  for (const auto m :
       {pc::PivotMethod::kRobust, pc::PivotMethod::kLeastSquares, pc::PivotMethod::kTwoStep, pc::PivotMethod::kSphere})
    for (const double noise : {0.0, 0.25})
      for (const double cone : {25.0, 45.0, 60.0}) {
        out.push_back({m, noise, noise * 0.4, 0.0, cone});
        if (m == pc::PivotMethod::kRobust) out.push_back({m, noise, noise * 0.4, 1.0 / 3.0, cone});
      }
  return out;
}

INSTANTIATE_TEST_SUITE_P(Methods, PivotSweep, ::testing::ValuesIn(cases()), caseName);

TEST(PivotMethods, LeastSquaresBreaksDownOnOutliersAndFailsTheGate) {
  pc::PivotSimOptions so;
  so.samples = 300;
  so.outlier_fraction = 1.0 / 3.0;
  const auto sim = pc::simulatePivot(so);
  pc::PivotOptions po;
  po.method = pc::PivotMethod::kLeastSquares;
  const auto r = pc::calibratePivot(sim.samples, po);
  ASSERT_TRUE(r.solved);
  EXPECT_GT(r.rms_error_mm, po.max_rms_mm);
  EXPECT_FALSE(r.passed());
  ASSERT_FALSE(r.gate_failures.empty());
  EXPECT_NE(r.gate_failures[0].find("RMS error"), std::string::npos);
}

TEST(PivotMethods, RobustEqualsLeastSquaresOnCleanData) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    pc::PivotSimOptions so;
    so.seed = seed;
    so.position_noise_mm = 0.3;
    so.orientation_noise_deg = 0.1;
    const auto sim = pc::simulatePivot(so);
    pc::PivotOptions lsq;
    lsq.method = pc::PivotMethod::kLeastSquares;
    const auto a = pc::calibratePivot(sim.samples, lsq);
    const auto b = pc::calibratePivot(sim.samples, {});
    EXPECT_TRUE(vectorNear(a.tip_offset_mm, b.tip_offset_mm, 0.1)) << "seed " << seed;
    EXPECT_TRUE(vectorNear(a.pivot_point_mm, b.pivot_point_mm, 0.1)) << "seed " << seed;
  }
}

TEST(PivotMethods, GivenThresholdIsHonoured) {
  pc::PivotSimOptions so;
  so.outlier_fraction = 0.2;
  so.outlier_min_mm = 2.0;
  so.outlier_max_mm = 3.0;
  const auto sim = pc::simulatePivot(so);
  pc::PivotOptions po;
  po.threshold_mm = 1.0;
  const auto r = pc::calibratePivot(sim.samples, po);
  ASSERT_TRUE(r.solved);
  EXPECT_DOUBLE_EQ(r.threshold_mm, 1.0);
  for (std::size_t i = 0; i < sim.samples.size(); ++i) EXPECT_EQ(r.inlier[i] != 0, r.residual_mm[i] <= 1.0) << i;
  EXPECT_EQ(r.samples_rejected, 40u);
}

TEST(PivotMethods, ParsesMethodNames) {
  EXPECT_EQ(pc::parsePivotMethod("two-step"), pc::PivotMethod::kTwoStep);
  EXPECT_EQ(pc::parsePivotMethod("lsq"), pc::PivotMethod::kLeastSquares);
  EXPECT_FALSE(pc::parsePivotMethod("ransac"));
}

}  // namespace
