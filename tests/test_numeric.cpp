// Numerical robustness (issue 7): trackers far from the origin, sub-degree
// rotation spans and nearly collinear landmarks get correct answers or their
// documented refusals. Seeded simulations with known truth.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "pivot_test_util.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/pipeline/landmark_registration.h"

namespace pivotal {
namespace {

using test::vectorNear;

cal::PivotSimOptions pivotSim(const Eigen::Vector3d& pivot_point, double cone_deg, std::uint64_t seed) {
  cal::PivotSimOptions o;
  o.samples = 400;
  o.pivot_point_mm = pivot_point;
  o.cone_deg = cone_deg;
  o.position_noise_mm = 0.1;
  o.orientation_noise_deg = 0.05;
  o.seed = seed;
  return o;
}

cal::PivotOptions lsq() {
  cal::PivotOptions o;
  o.method = cal::PivotMethod::kLeastSquares;
  return o;
}

// The same noise realisation 10⁴ mm from the origin and near it: the tip
// offset agrees to far below the noise (the sums are centred), and both are
// within 4 reported σ of the truth.
TEST(NumericCalibration, TenToTheFourMillimetresFromTheOriginGivesTheSameAnswer) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto near = cal::simulatePivot(pivotSim(Eigen::Vector3d(140, -60, -1040), 45.0, seed));
    const auto far = cal::simulatePivot(pivotSim(Eigen::Vector3d(1.2e4, -9.5e3, 1.1e4), 45.0, seed));
    for (const auto method : {cal::PivotMethod::kLeastSquares, cal::PivotMethod::kRobust}) {
      cal::PivotOptions o;
      o.method = method;
      const cal::PivotResult a = cal::calibratePivot(near.samples, o);
      const cal::PivotResult b = cal::calibratePivot(far.samples, o);
      ASSERT_TRUE(a.solved && b.solved) << a.refusal << b.refusal;
      EXPECT_TRUE(vectorNear(b.tip_offset_mm, a.tip_offset_mm, 1e-3)) << cal::toString(method);
      EXPECT_TRUE(vectorNear(b.pivot_point_mm - far.pivot_point_mm, a.pivot_point_mm - near.pivot_point_mm, 1e-3));
      EXPECT_NEAR(b.rms_error_mm, a.rms_error_mm, 1e-6);
      for (int k = 0; k < 3; ++k) {
        EXPECT_LT(std::abs(b.tip_offset_mm(k) - far.tip_offset_mm(k)), 4.0 * b.tip_offset_sd_mm(k)) << k;
        EXPECT_NEAR(b.tip_offset_sd_mm(k), a.tip_offset_sd_mm(k), 1e-3 * a.tip_offset_sd_mm(k)) << k;
      }
    }
  }
}

// A span well below a degree: refused with the documented reason, far from
// the origin as near it (nothing is solved that the data cannot support).
// Without spin about the shaft the pointer hardly rotated at all; with the
// simulator's ±20° of spin it rotated about the shaft only, which leaves the
// tip offset along the shaft unobserved.
TEST(NumericCalibration, SubDegreeRotationSpanIsRefusedWithTheDocumentedMessage) {
  for (const double cone : {0.1, 0.3}) {
    for (const Eigen::Vector3d& q : {Eigen::Vector3d(140, -60, -1040), Eigen::Vector3d(1.2e4, -9.5e3, 1.1e4)}) {
      SCOPED_TRACE(cone);
      cal::PivotSimOptions still = pivotSim(q, cone, 5);
      still.spin_deg = cone;
      const cal::PivotResult r = cal::calibratePivot(cal::simulatePivot(still).samples, lsq());
      EXPECT_FALSE(r.solved);
      EXPECT_NE(r.refusal.find("the pointer hardly rotated"), std::string::npos) << r.refusal;
      EXPECT_NE(r.refusal.find("pivot it about ±45° each way"), std::string::npos) << r.refusal;
      const cal::PivotResult spun = cal::calibratePivot(cal::simulatePivot(pivotSim(q, cone, 5)).samples, lsq());
      EXPECT_FALSE(spun.solved);
      EXPECT_NE(spun.refusal.find("rotation about one axis only"), std::string::npos) << spun.refusal;
      EXPECT_NE(spun.refusal.find("(0.08, -0.02, 1.00)"), std::string::npos) << "the shaft: " << spun.refusal;
    }
  }
}

// A few degrees of tilt: solved, but the uncertainty of the tip offset along
// the shaft (observed by tilting only) grows as the span shrinks and stays
// honest (the truth within 4σ on every axis), and the coverage gate fails.
TEST(NumericCalibration, SmallSpanGivesAnHonestlyLargeUncertainty) {
  const Eigen::Vector3d q(1.2e4, -9.5e3, 1.1e4);
  const cal::PivotResult wide = cal::calibratePivot(cal::simulatePivot(pivotSim(q, 45.0, 7)).samples, lsq());
  ASSERT_TRUE(wide.solved);
  double previous_sd = 0.0;
  for (const double cone : {6.0, 3.0}) {
    const auto sim = cal::simulatePivot(pivotSim(q, cone, 7));
    const cal::PivotResult r = cal::calibratePivot(sim.samples, lsq());
    ASSERT_TRUE(r.solved) << cone << ": " << r.refusal;
    EXPECT_FALSE(r.passed()) << "a span of " << cone << "° must fail the coverage gate";
    EXPECT_GT(r.tip_offset_sd_mm(2), 3.0 * wide.tip_offset_sd_mm(2)) << cone;
    EXPECT_GT(r.tip_offset_sd_mm(2), previous_sd) << cone;
    previous_sd = r.tip_offset_sd_mm(2);
    for (int k = 0; k < 3; ++k)
      EXPECT_LT(std::abs(r.tip_offset_mm(k) - sim.tip_offset_mm(k)), 4.0 * r.tip_offset_sd_mm(k)) << cone << " " << k;
  }
}

// ---------------------------------------------------------------- landmarks

std::vector<pipeline::LabeledPoint> labelled(const std::vector<Eigen::Vector3d>& points) {
  std::vector<pipeline::LabeledPoint> out;
  for (std::size_t i = 0; i < points.size(); ++i) out.push_back({"L" + std::to_string(i + 1), points[i]});
  return out;
}

Eigen::Isometry3d someTransform(const Eigen::Vector3d& t) {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  m.translation() = t;
  return m;
}

// Model landmarks near their origin, digitized ones 10⁴ mm away in the
// tracker: the transform is exact without noise and FRE matches the same
// noise near the origin.
TEST(NumericLandmarks, TenToTheFourMillimetresFromTheOriginIsExact) {
  const std::vector<Eigen::Vector3d> model = {{0, 0, 0}, {80, 5, 3}, {10, 60, -4}, {-30, 20, 40}, {50, -40, 25}};
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (const double sigma : {0.0, 1.0}) {
    std::vector<Eigen::Vector3d> near_pts, far_pts;
    const Eigen::Isometry3d near_from_model = someTransform(Eigen::Vector3d(20, -30, 10));
    const Eigen::Isometry3d far_from_model = someTransform(Eigen::Vector3d(1.2e4, -9.5e3, 1.1e4));
    for (const auto& m : model) {
      const Eigen::Vector3d e(sigma * noise(rng), sigma * noise(rng), sigma * noise(rng));
      near_pts.push_back(near_from_model * m + e);
      far_pts.push_back(far_from_model * m + e);
    }
    const auto a = pipeline::registerLandmarks(labelled(near_pts), labelled(model));
    const auto b = pipeline::registerLandmarks(labelled(far_pts), labelled(model));
    const Eigen::Matrix4d truth = far_from_model.inverse().matrix();
    if (sigma == 0.0) {
      EXPECT_LT((b.model_from_reference - truth).block(0, 0, 3, 3).norm(), 1e-12);
      EXPECT_LT((b.model_from_reference - truth).col(3).norm(), 1e-8);
      EXPECT_LT(b.fre_rms_mm, 1e-8);
    }
    EXPECT_NEAR(b.fre_rms_mm, a.fre_rms_mm, 1e-8);
    EXPECT_NEAR(b.fle_mm, a.fle_mm, 1e-8);
    ASSERT_EQ(a.predicted_tre.size(), b.predicted_tre.size());
    for (std::size_t i = 0; i < a.predicted_tre.size(); ++i)
      EXPECT_NEAR(b.predicted_tre[i].tre_mm, a.predicted_tre[i].tre_mm, 1e-8);
  }
}

// Five landmarks on a line with a perpendicular wiggle scaled to put the
// line-spread ratio just below and just above the 0.05 threshold, 10⁴ mm
// from the origin: refused below (with the threshold named), registered
// above.
TEST(NumericLandmarks, NearlyCollinearAroundTheThresholdOnBothSides) {
  const std::vector<Eigen::Vector3d> along = {{-80, 0, 0}, {-40, 0, 0}, {0, 0, 0}, {40, 0, 0}, {80, 0, 0}};
  const std::vector<Eigen::Vector3d> wiggle = {{0, 1, 0}, {0, -1, 1}, {0, 0, -1}, {0, 1, 1}, {0, -1, -1}};
  const auto withRatio = [&](double ratio) {
    std::vector<Eigen::Vector3d> p;
    for (std::size_t i = 0; i < along.size(); ++i) p.push_back(along[i] + wiggle[i]);
    const double r0 = pipeline::lineSpreadRatio(p);
    // The ratio is linear in the wiggle's size while it is small.
    std::vector<Eigen::Vector3d> out;
    for (std::size_t i = 0; i < along.size(); ++i) out.push_back(along[i] + wiggle[i] * (ratio / r0));
    return out;
  };
  const Eigen::Isometry3d far_from_model = someTransform(Eigen::Vector3d(1.2e4, -9.5e3, 1.1e4));
  for (const double ratio : {0.045, 0.049, 0.051, 0.055}) {
    SCOPED_TRACE(ratio);
    const std::vector<Eigen::Vector3d> model = withRatio(ratio);
    ASSERT_NEAR(pipeline::lineSpreadRatio(model), ratio, 1e-4);
    std::vector<Eigen::Vector3d> digitized;
    for (const auto& m : model) digitized.push_back(far_from_model * m);
    if (ratio < 0.05) {
      try {
        (void)pipeline::registerLandmarks(labelled(digitized), labelled(model));
        ADD_FAILURE() << "nearly collinear landmarks were registered";
      } catch (const pipeline::RegistrationRefused& e) {
        EXPECT_NE(std::string(e.what()).find("collinearity_threshold"), std::string::npos) << e.what();
      }
    } else {
      const auto r = pipeline::registerLandmarks(labelled(digitized), labelled(model));
      EXPECT_LT((r.model_from_reference - far_from_model.inverse().matrix()).block(0, 0, 3, 3).norm(), 1e-9);
      EXPECT_LT(r.fre_rms_mm, 1e-8);
      EXPECT_FALSE(r.warnings.empty()) << "a weak rotation about the line must be warned of";
    }
  }
}

}  // namespace
}  // namespace pivotal
