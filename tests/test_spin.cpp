// Spin calibration (cal::calibrateSpin, cal::findSpinSegment, the tip frame)
// against simulated recordings with a known shaft direction.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "pivotal/cal/numbers.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/cal/spin.h"
#include "test_util.h"

namespace cal = pivotal::cal;

namespace {

constexpr double kDeg = pivotal::kPi / 180.0;

// A pointer whose sensor sits 15° off the shaft's line (as on an optical
// probe whose marker array is beside the shaft).
cal::PivotSimOptions spinOptions(std::uint64_t seed) {
  cal::PivotSimOptions o;
  o.motion = cal::PivotMotion::kSpin;
  o.samples = 150;
  o.rate_hz = 30.0;
  o.seed = seed;
  const Eigen::Vector3d p = o.tip_offset_mm.normalized();
  o.shaft_direction = Eigen::AngleAxisd(15.0 * kDeg, p.unitOrthogonal()) * p;
  return o;
}

double angleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

// Normalized estimation error squared of the axis in its tangent plane
// (χ² with 2 degrees of freedom when the covariance is honest).
double axisNees(const cal::SpinResult& r, const Eigen::Vector3d& truth) {
  const Eigen::Vector3d e = truth - r.axis_sensor * r.axis_sensor.dot(truth);
  Eigen::Matrix<double, 3, 2> u;
  u.col(0) = r.axis_sensor.unitOrthogonal();
  u.col(1) = r.axis_sensor.cross(u.col(0));
  const Eigen::Vector2d e2 = u.transpose() * e;
  const Eigen::Matrix2d c = u.transpose() * r.axis_covariance_rad2 * u;
  return e2.dot(c.inverse() * e2);
}

}  // namespace

TEST(Spin, RecoversTheShaftOfASpinOnlyRecording) {
  const cal::PivotSimOptions o = spinOptions(3);
  const cal::PivotSimulation sim = cal::simulatePivot(o);
  const cal::SpinResult r = cal::calibrateSpin(sim.samples, sim.tip_offset_mm);
  ASSERT_TRUE(r.solved) << r.refusal;
  EXPECT_TRUE(r.passed()) << (r.gate_failures.empty() ? "" : r.gate_failures.front());
  EXPECT_EQ(r.samples_used, 150U);
  EXPECT_LT(angleDeg(r.axis_sensor, sim.shaft_direction), 4.0 * r.axis_sd_deg + 1e-9);
  EXPECT_LT(angleDeg(r.axis_sensor, sim.shaft_direction), 0.1);
  EXPECT_GT(r.axis_sensor.dot(sim.tip_offset_mm), 0.0) << "+Z points from the sensor's end toward the tip";
  EXPECT_NEAR(r.axis_to_tip_offset_deg, 15.0, 0.2);
  EXPECT_NEAR(r.spin_range_deg, 180.0, 3.0);
  EXPECT_NEAR(r.orientation_noise_deg, o.orientation_noise_deg, 0.3 * o.orientation_noise_deg);
  EXPECT_LT(r.tilt_rms_deg, 0.2);
  EXPECT_LT(r.tip_rms_mm, 0.3);
  // The tip frame: +Z along the shaft, right-handed and orthonormal.
  const Eigen::Matrix3d f = cal::tipFrameRotation(r.axis_sensor);
  EXPECT_LT((f.transpose() * f - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(f.determinant(), 1.0, 1e-12);
  EXPECT_LT((f.col(2) - r.axis_sensor).norm(), 1e-12);
}

TEST(Spin, TheTipFrameFollowsTheDocumentedRule) {
  // X is the sensor's x axis made perpendicular to the shaft...
  const Eigen::Vector3d z = Eigen::Vector3d(0.1, 0.2, -1.0).normalized();
  const Eigen::Matrix3d f = cal::tipFrameRotation(z);
  const Eigen::Vector3d x_expected = (Eigen::Vector3d::UnitX() - z * z.x()).normalized();
  EXPECT_LT((f.col(0) - x_expected).norm(), 1e-12);
  EXPECT_LT((f.col(1) - z.cross(x_expected)).norm(), 1e-12);
  // ...or its y axis when x lies within 20° of the shaft, either way.
  for (const double sign : {1.0, -1.0}) {
    const Eigen::Vector3d near_x = Eigen::Vector3d(sign, 0.3, 0.1).normalized();
    ASSERT_LT(std::acos(std::abs(near_x.x())) / kDeg, 20.0);
    const Eigen::Matrix3d g = cal::tipFrameRotation(near_x);
    EXPECT_LT((g.col(0) - (Eigen::Vector3d::UnitY() - near_x * near_x.y()).normalized()).norm(), 1e-12);
    EXPECT_NEAR(g.determinant(), 1.0, 1e-12);
  }
  // A shaft along the sensor's z (the usual EM needle): the frame is the sensor's own.
  EXPECT_LT((cal::tipFrameRotation(Eigen::Vector3d::UnitZ()) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

// The reported covariance is honest: over seeded recordings at the noise of
// optical and EM trackers, the axis error's NEES is χ² with 2 dof.
TEST(Spin, TheAxisUncertaintyIsHonest) {
  struct Case {
    const char* name;
    double position_mm, orientation_deg, range_deg, rate_hz;
  };
  const Case cases[] = {
      {"optical", 0.25, 0.1, 180.0, 60.0}, {"EM", 0.7, 0.3, 180.0, 40.0}, {"EM, 90° spin", 0.7, 0.3, 90.0, 15.0}};
  const int trials = pivotal::test::scaled(200, 40);
  for (const Case& c : cases) {
    double sum = 0.0;
    int beyond = 0;
    for (int t = 0; t < trials; ++t) {
      cal::PivotSimOptions o = spinOptions(1000 + static_cast<std::uint64_t>(t));
      o.position_noise_mm = c.position_mm;
      o.orientation_noise_deg = c.orientation_deg;
      o.spin_range_deg = c.range_deg;
      o.rate_hz = c.rate_hz;
      o.samples = static_cast<int>(5.0 * c.rate_hz);  // five seconds of spinning
      const cal::PivotSimulation sim = cal::simulatePivot(o);
      const cal::SpinResult r = cal::calibrateSpin(sim.samples, sim.tip_offset_mm);
      ASSERT_TRUE(r.solved) << c.name << ": " << r.refusal;
      const double nees = axisNees(r, sim.shaft_direction);
      sum += nees;
      if (nees > 5.991) ++beyond;  // the 95 % point of χ²₂
    }
    const double mean = sum / trials;
    const double share = static_cast<double>(beyond) / trials;
    // Mean of χ²₂ is 2 with sd 2/√n per trial mean; 5 % beyond the 95 % point.
    EXPECT_NEAR(mean, 2.0, 4.0 * 2.0 / std::sqrt(trials) + 0.1) << c.name;
    EXPECT_NEAR(share, 0.05, 4.0 * std::sqrt(0.05 * 0.95 / trials) + 0.01) << c.name;
  }
}

TEST(Spin, FindsTheSpinAfterThePivotingInOneRecording) {
  for (std::uint64_t seed = 11; seed < 21; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    cal::PivotSimOptions o = spinOptions(seed);
    o.motion = cal::PivotMotion::kCone;
    o.samples = 400;
    o.spin_samples = 200;
    o.position_noise_mm = 0.25;
    o.orientation_noise_deg = 0.1;
    const cal::PivotSimulation sim = cal::simulatePivot(o);
    ASSERT_EQ(sim.spin_first, 400U);
    // Pivoting over the whole recording: the spin poses keep the tip in the divot too.
    const cal::PivotResult pivot = cal::calibratePivot(sim.samples);
    ASSERT_TRUE(pivot.passed());
    EXPECT_LT((pivot.tip_offset_mm - sim.tip_offset_mm).norm(), 0.5);
    const cal::SpinSegment seg = cal::findSpinSegment(sim.samples, pivot.tip_offset_mm);
    ASSERT_TRUE(seg.found) << seg.reason;
    EXPECT_GE(seg.first, 400U);
    EXPECT_LE(seg.first, 400U + 5U) << "grown to the spin's start";
    EXPECT_GE(seg.last, 600U - 1U - 5U);
    EXPECT_LE(seg.last, 599U);
    const std::vector<cal::PivotSample> spin(sim.samples.begin() + static_cast<std::ptrdiff_t>(seg.first),
                                             sim.samples.begin() + static_cast<std::ptrdiff_t>(seg.last + 1));
    const cal::SpinResult r = cal::calibrateSpin(spin, pivot.tip_offset_mm);
    ASSERT_TRUE(r.passed()) << r.refusal;
    EXPECT_LT(angleDeg(r.axis_sensor, sim.shaft_direction), 4.0 * r.axis_sd_deg);
    // No spin in a pivot-only recording.
    o.spin_samples = 0;
    EXPECT_FALSE(cal::findSpinSegment(cal::simulatePivot(o).samples, sim.tip_offset_mm).found);
  }
}

TEST(Spin, RefusesWhatIsNotASpin) {
  cal::PivotSimOptions o = spinOptions(5);
  // Held still: nothing to see.
  o.spin_range_deg = 4.0;
  cal::SpinResult r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("turned only"), std::string::npos) << r.refusal;
  EXPECT_NE(r.refusal.find("at least 60°"), std::string::npos) << "says how much is needed: " << r.refusal;
  // Pivoting in a cone: the shaft tilts tens of degrees.
  o = spinOptions(5);
  o.motion = cal::PivotMotion::kCone;
  r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("pivot, not spin"), std::string::npos) << r.refusal;
  // Tilting about one axis turns about one sensor axis, but across the shaft.
  o.motion = cal::PivotMotion::kOneAxis;
  r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("not turning about the shaft"), std::string::npos) << r.refusal;
  // Fewer than three poses.
  o = spinOptions(5);
  o.samples = 2;
  EXPECT_FALSE(cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm).solved);
}

TEST(Spin, GatesTooLittleSpinAWobbleAndATipThatLeftTheDivot) {
  cal::PivotSimOptions o = spinOptions(7);
  o.spin_range_deg = 40.0;
  cal::SpinResult r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  ASSERT_TRUE(r.solved);
  ASSERT_EQ(r.gate_failures.size(), 1U);
  EXPECT_NE(r.gate_failures[0].find("spin range"), std::string::npos);
  // The axis wanders: the shaft circles 5° about its lean while turning.
  o = spinOptions(7);
  o.spin_wobble_deg = 5.0;
  r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  ASSERT_TRUE(r.solved);
  EXPECT_NEAR(r.tilt_rms_deg, 5.0, 1.0);
  ASSERT_FALSE(r.gate_failures.empty());
  EXPECT_NE(r.gate_failures[0].find("wobbled"), std::string::npos);
  o.spin_wobble_deg = 15.0;
  EXPECT_FALSE(cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm).solved);
  // The tip slips 6 mm out of the divot halfway.
  o = spinOptions(7);
  o.slip_mm = 6.0;
  r = cal::calibrateSpin(cal::simulatePivot(o).samples, o.tip_offset_mm);
  ASSERT_TRUE(r.solved);
  EXPECT_NEAR(r.tip_rms_mm, 3.0, 0.3);
  ASSERT_FALSE(r.gate_failures.empty());
  EXPECT_NE(r.gate_failures.back().find("left the divot"), std::string::npos);
  // Invalid frames are counted and left out; repeated poses too.
  o = spinOptions(7);
  o.invalid_fraction = 0.2;
  cal::PivotSimulation sim = cal::simulatePivot(o);
  sim.samples[10] = sim.samples[9];
  sim.samples[10].status = sim.samples[9].status;
  r = cal::calibrateSpin(sim.samples, o.tip_offset_mm);
  ASSERT_TRUE(r.passed());
  EXPECT_EQ(r.samples_invalid + r.samples_used + r.samples_repeated, 150U);
  EXPECT_GE(r.samples_invalid, 29U);
}

// The table of the closing note: the shaft's angle error by tracker noise and
// frame rate over five seconds of half-turn spinning (printed, not asserted:
// the NEES test above checks the uncertainty).
TEST(Spin, AccuracyTable) {
  struct Noise {
    const char* name;
    double position_mm, orientation_deg;
  };
  const Noise noises[] = {{"optical (0.25 mm, 0.1°)", 0.25, 0.1}, {"EM (0.7 mm, 0.3°)", 0.7, 0.3}};
  const int trials = pivotal::test::scaled(100, 20);
  std::printf("| noise | rate | RMS angle error | mean reported 1σ (worst tangent) |\n|---|---|---|---|\n");
  for (const Noise& n : noises) {
    for (const double rate : {15.0, 30.0, 60.0}) {
      double ss = 0.0;
      double sd = 0.0;
      for (int t = 0; t < trials; ++t) {
        cal::PivotSimOptions o = spinOptions(5000 + static_cast<std::uint64_t>(t));
        o.position_noise_mm = n.position_mm;
        o.orientation_noise_deg = n.orientation_deg;
        o.rate_hz = rate;
        o.samples = static_cast<int>(5.0 * rate);
        const cal::PivotSimulation sim = cal::simulatePivot(o);
        const cal::SpinResult r = cal::calibrateSpin(sim.samples, sim.tip_offset_mm);
        ASSERT_TRUE(r.solved);
        const double e = angleDeg(r.axis_sensor, sim.shaft_direction);
        ss += e * e;
        sd += r.axis_sd_deg;
      }
      std::printf("| %s | %.0f Hz | %.4f° | %.4f° |\n", n.name, rate, std::sqrt(ss / trials), sd / trials);
    }
  }
}
