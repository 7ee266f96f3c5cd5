// Numerical robustness: trackers far from the origin, sub-degree
// rotation spans and nearly collinear landmarks get correct answers or their
// documented refusals. Seeded simulations with known truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "digitize_test_util.h"
#include "pivot_test_util.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/digitize/digitize.h"
#include "pivotal/register/landmark_registration.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"
#include "pivotal/simulate/simulate_session.h"
#include "surface_test_util.h"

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

// Surface registration with the mesh and the tracker both about 10⁴ mm from
// their origins: the same sweep, the same noise and the same start offset
// (5° about the mesh centre, 5 mm) as near the origin give the same error
// against the truth and the same uncertainty. The mesh index and the ICP
// work about the mesh's centre, so nothing of the 10⁴ mm reaches the normal
// equations; without that, squaring 10⁴ mm lever arms would cost about 8
// of double's 16 digits.
TEST(NumericSurface, TenToTheFourMillimetresFromTheOriginGivesTheSameAnswer) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const io::Mesh near_mesh = pipeline::makePhantomMesh(40, 48);
  const Eigen::Vector3d model_shift(1.2e4, -9.5e3, 1.1e4), reference_shift(-1.1e4, 1.3e4, 9.0e3);
  io::Mesh far_mesh = near_mesh;
  for (auto& v : far_mesh.vertices) v += model_shift;
  const pipeline::MeshIndex near_index(near_mesh), far_index(far_mesh);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto sweep = test::sessionSweep(near_mesh, 0.1, 0.0, seed);
    std::vector<Eigen::Vector3d> far_points = sweep.points;
    for (auto& q : far_points) q += reference_shift;
    const Eigen::Isometry3d near_truth = sweep.model_from_reference;
    const Eigen::Isometry3d far_truth =
        Eigen::Translation3d(model_shift) * near_truth * Eigen::Translation3d(-reference_shift);
    Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
    d.linear() = Eigen::AngleAxisd(5.0 * kDeg, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    d.translation() = 5.0 * Eigen::Vector3d(-2, 1, 1).normalized();
    const Eigen::Isometry3d near_start = d * near_truth;  // about the phantom's centre, the origin
    const Eigen::Isometry3d far_start =
        Eigen::Translation3d(model_shift) * d * Eigen::Translation3d(-model_shift) * far_truth;
    const pipeline::SurfaceRegistrationSettings settings;
    const auto a = pipeline::registerSurface(near_index, sweep.points, near_start.matrix(), settings);
    const auto b = pipeline::registerSurface(far_index, far_points, far_start.matrix(), settings);
    ASSERT_TRUE(a.converged && b.converged) << seed;
    // Rotation error, and the translation error where the sweep is (the
    // translation column itself moves with any rotation error times the
    // 10⁴ mm lever arm to the reference frame's origin).
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& q : sweep.points) centroid += q;
    centroid /= static_cast<double>(sweep.points.size());
    const auto at = [](const Eigen::Matrix4d& m, const Eigen::Vector3d& q) -> Eigen::Vector3d {
      return m.topLeftCorner<3, 3>() * q + m.topRightCorner<3, 1>();
    };
    const double rot_a = test::transformError(a.model_from_reference, near_truth).first;
    const double rot_b = test::transformError(b.model_from_reference, far_truth).first;
    const double tra_a = (at(a.model_from_reference, centroid) - near_truth * centroid).norm();
    const Eigen::Vector3d far_centroid = centroid + reference_shift;
    const double tra_b = (at(b.model_from_reference, far_centroid) - far_truth * far_centroid).norm();
    EXPECT_LT(rot_b, 0.05) << seed;
    EXPECT_LT(tra_b, 0.1) << seed;
    EXPECT_NEAR(rot_b, rot_a, 1e-4) << seed;
    EXPECT_NEAR(tra_b, tra_a, 1e-4) << seed;
    EXPECT_NEAR(b.rms_mm, a.rms_mm, 1e-6) << seed;
    EXPECT_EQ(b.points_used, a.points_used) << seed;
    // The uncertainty at the sweep's centroid does not depend on where the
    // frames sit.
    for (int k = 0; k < 6; ++k) {
      const double sa = std::sqrt(a.covariance_at_centroid(k, k)), sb = std::sqrt(b.covariance_at_centroid(k, k));
      EXPECT_GT(sa, 0.0) << seed << " axis " << k;
      EXPECT_NEAR(sb, sa, 1e-3 * sa) << seed << " axis " << k;
    }
  }
}

// Digitizing with the pointer and the reference both 10⁴ mm from the
// tracker's origin (a tracker frame far from the work, or an NDI volume
// offset): Eq. 1 in the reference frame, g = (T_ref⁻¹ T_tool) p, gives the
// same landmarks and sweep points as the same motion near the origin, to
// rounding (10⁴ mm · 2⁻⁵² ≈ 2e-12 mm per operation).
test::SessionBuilder farSession(const Eigen::Vector3d& where) {
  test::SessionBuilder b;
  b.tracker_from_reference = [where](double t) {
    return test::rotationPose(Eigen::Vector3d(0.3, 1, 0.2), 0.4 + 0.05 * t, where + Eigen::Vector3d(3 * t, 0, 0));
  };
  b.tip = Eigen::Vector3d(0, 0, 50);
  const std::vector<Eigen::Vector3d> touch = {{10, 20, 5}, {60, -10, 0}, {-30, 40, 12}};
  for (const auto& g : touch) {
    b.travel(g, 1.0);
    b.pivot(g, 2.5);
  }
  b.travel(Eigen::Vector3d(0, 0, 80), 1.0);
  return b;
}

TEST(NumericDigitize, TenToTheFourMillimetresFromTheTrackerOriginGivesTheSamePoints) {
  const test::SessionBuilder near = farSession({100, -50, -900});
  const test::SessionBuilder far = farSession({1e4, -1e4, 1e4});
  io::ToolCalibration tool;
  tool.tip_offset_mm = near.p;
  pipeline::TipStream near_lm(near.source(), "Stylus", "Reference", {}),
      far_lm(far.source(), "Stylus", "Reference", {});
  const auto a = pipeline::digitizeLandmarks(near_lm, tool, {});
  const auto b = pipeline::digitizeLandmarks(far_lm, tool, {});
  ASSERT_EQ(a.landmarks.size(), 3u);
  ASSERT_EQ(b.landmarks.size(), 3u);
  const std::vector<Eigen::Vector3d> touch = {{10, 20, 5}, {60, -10, 0}, {-30, 40, 12}};
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_LT((a.landmarks[k].position_mm - touch[k]).norm(), 1e-9) << k;
    EXPECT_LT((b.landmarks[k].position_mm - touch[k]).norm(), 1e-8) << k;
    EXPECT_EQ(a.landmarks[k].frame_count, b.landmarks[k].frame_count) << k;
  }
  pipeline::TipStream near_sw(near.source(), "Stylus", "Reference", {}),
      far_sw(far.source(), "Stylus", "Reference", {});
  const auto sa = pipeline::digitizeSweep(near_sw, tool, {});
  const auto sb = pipeline::digitizeSweep(far_sw, tool, {});
  ASSERT_GT(sa.points.size(), 100u);
  ASSERT_EQ(sa.points.size(), sb.points.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < sa.points.size(); ++i) {
    EXPECT_EQ(sa.points[i].frame, sb.points[i].frame);
    worst = std::max(worst, (sa.points[i].position_mm - sb.points[i].position_mm).norm());
  }
  EXPECT_LT(worst, 1e-8);
}

}  // namespace
}  // namespace pivotal
