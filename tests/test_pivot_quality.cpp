// Quality report, refusals, gates and the slip check.
#include <gtest/gtest.h>

#include <limits>

#include "pivot_test_util.h"
#include "pivotal/cal/pivot_quality.h"
#include "pivotal/cal/simulate.h"

namespace pc = pivotal::cal;
using pivotal::PoseStatus;

namespace {

pc::PivotSimulation simulate(pc::PivotSimOptions o = {}) { return pc::simulatePivot(o); }

bool contains(const std::vector<std::string>& v, const std::string& what) {
  for (const auto& s : v)
    if (s.find(what) != std::string::npos) return true;
  return false;
}

TEST(PivotRefusal, FewerThanThreePoses) {
  pc::PivotSimOptions o;
  o.samples = 2;
  const auto r = pc::calibratePivot(simulate(o).samples);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("at least 3"), std::string::npos) << r.refusal;
}

TEST(PivotRefusal, AllFramesInvalid) {
  auto sim = simulate();
  for (auto& s : sim.samples) s.status = PoseStatus::kInvalid;
  const auto r = pc::calibratePivot(sim.samples);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("all 200 frames are invalid"), std::string::npos) << r.refusal;
}

TEST(PivotRefusal, EmptyInput) {
  const auto r = pc::calibratePivot({});
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("no poses"), std::string::npos);
}

TEST(PivotRefusal, RotationAboutOneAxisOnly) {
  pc::PivotSimOptions o;
  o.motion = pc::PivotMotion::kOneAxis;
  for (const auto m : {pc::PivotMethod::kRobust, pc::PivotMethod::kLeastSquares, pc::PivotMethod::kSphere}) {
    pc::PivotOptions po;
    po.method = m;
    const auto r = pc::calibratePivot(simulate(o).samples, po);
    EXPECT_FALSE(r.solved) << pc::toString(m);
    EXPECT_NE(r.refusal.find("one axis only"), std::string::npos) << r.refusal;
  }
}

TEST(PivotRefusal, NoRotationAtAll) {
  pc::PivotSimOptions o;
  o.motion = pc::PivotMotion::kStill;
  const auto r = pc::calibratePivot(simulate(o).samples);
  EXPECT_FALSE(r.solved);
  EXPECT_NE(r.refusal.find("hardly rotated"), std::string::npos) << r.refusal;
}

TEST(PivotRefusal, SubDegreeSpanIsRefusedNotGuessed) {
  pc::PivotSimOptions o;
  o.cone_deg = 0.2;
  o.spin_deg = 0.0;
  const auto r = pc::calibratePivot(simulate(o).samples);
  EXPECT_FALSE(r.solved) << "p = " << r.tip_offset_mm.transpose();
}

TEST(PivotRefusal, BadSettingsThrow) {
  pc::PivotOptions po;
  po.max_rms_mm = -1;
  EXPECT_THROW(pc::calibratePivot(simulate().samples, po), std::invalid_argument);
}

TEST(PivotQuality, InvalidAndBrokenSamplesAreCountedNotUsed) {
  auto sim = simulate();
  sim.samples[3].status = PoseStatus::kInvalid;
  sim.samples[5].position.x() = std::numeric_limits<double>::quiet_NaN();
  sim.samples[7].rotation *= 1.1;         // far from orthonormal
  sim.samples[9].rotation(0, 0) += 4e-4;  // six-digit rounding: repaired
  const auto r = pc::calibratePivot(sim.samples);
  ASSERT_TRUE(r.solved);
  EXPECT_EQ(r.samples_total, 200u);
  EXPECT_EQ(r.samples_invalid, 3u);
  EXPECT_EQ(r.status[3], PoseStatus::kInvalid);
  EXPECT_EQ(r.status[5], PoseStatus::kNonFinite);
  EXPECT_EQ(r.status[7], PoseStatus::kNotOrthonormal);
  EXPECT_EQ(r.status[9], PoseStatus::kOk);
  EXPECT_TRUE(std::isnan(r.residual_mm[5]));
  EXPECT_EQ(r.inlier[7], 0);
  EXPECT_TRUE(contains(r.warnings, "3 of 200 frames had no usable pose"));
}

TEST(PivotQuality, ResidualStatisticsAreOverUsedSamples) {
  const auto sim = simulate();
  pc::PivotOptions po;
  po.method = pc::PivotMethod::kLeastSquares;
  const auto r = pc::calibratePivot(sim.samples, po);
  double s = 0, s2 = 0, mx = 0;
  for (std::size_t i = 0; i < sim.samples.size(); ++i) {
    const double d = (sim.samples[i].position + sim.samples[i].rotation * r.tip_offset_mm - r.pivot_point_mm).norm();
    EXPECT_NEAR(r.residual_mm[i], d, 1e-9);  // rotations were re-orthonormalized
    s += d;
    s2 += d * d;
    mx = std::max(mx, d);
  }
  EXPECT_NEAR(r.mean_error_mm, s / 200, 1e-9);
  EXPECT_NEAR(r.rms_error_mm, std::sqrt(s2 / 200), 1e-9);
  EXPECT_NEAR(r.max_error_mm, mx, 1e-9);
}

TEST(PivotQuality, ConditionNumberIsThatOfTheStackedMatrix) {
  const auto sim = simulate();
  pc::PivotOptions po;
  po.method = pc::PivotMethod::kLeastSquares;
  const auto r = pc::calibratePivot(sim.samples, po);
  Eigen::MatrixXd x(3 * 200, 6);
  for (int i = 0; i < 200; ++i) {
    x.block<3, 3>(3 * i, 0).setIdentity();
    x.block<3, 3>(3 * i, 3) = -sim.samples[static_cast<std::size_t>(i)].rotation;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(x);
  const auto sv = svd.singularValues();
  EXPECT_NEAR(r.condition_number, sv(0) / sv(5), 1e-9 * sv(0) / sv(5));
}

TEST(PivotQuality, CoverageGrowsWithTheConeAndReadsAsASpan) {
  double previous = 0.0;
  for (const double cone : {10.0, 25.0, 45.0}) {
    pc::PivotSimOptions o;
    o.cone_deg = cone;
    const auto r = pc::calibratePivot(simulate(o).samples);
    ASSERT_TRUE(r.solved);
    EXPECT_GT(r.coverage_deg(0), previous);
    previous = r.coverage_deg(0);
    // Sorted ascending, never beyond what rotation can give.
    EXPECT_LE(r.coverage_deg(0), r.coverage_deg(1));
    EXPECT_LE(r.coverage_deg(1), r.coverage_deg(2));
  }
  // A uniform tilt of ±a about one axis gives span 2a exactly in the small-angle
  // limit: check the scale on samples tilted ±5° about x and ±5° about y.
  std::vector<pc::PivotSample> s;
  for (int i = 0; i <= 2000; ++i) {
    const double a = (-5.0 + 10.0 * i / 2000.0) * M_PI / 180.0;
    pc::PivotSample p;
    p.rotation = Eigen::AngleAxisd(a, i % 2 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.position = -p.rotation * Eigen::Vector3d(0, 0, -100);
    s.push_back(p);
  }
  const auto r = pc::calibratePivot(s, {});
  ASSERT_TRUE(r.solved);
  // z moves under every tilt: its span is the full 10°. x and y each move
  // under half of the samples only: 10°/√2.
  EXPECT_NEAR(r.coverage_deg(2), 10.0, 0.05);
  EXPECT_NEAR(r.coverage_deg(0), 10.0 / std::sqrt(2.0), 0.05);
  EXPECT_NEAR(r.coverage_deg(1), 10.0 / std::sqrt(2.0), 0.05);
}

TEST(PivotQuality, RotationSpanMatchesBruteForce) {
  const auto sim = simulate();
  const auto r = pc::calibratePivot(sim.samples);
  double best = 0.0;
  for (std::size_t a = 0; a < 200; ++a)
    for (std::size_t b = a + 1; b < 200; ++b)
      if (r.inlier[a] && r.inlier[b])
        best = std::max(best, pivotal::rotationAngle(sim.samples[a].rotation, sim.samples[b].rotation));
  EXPECT_NEAR(r.rotation_span_deg, best * 180.0 / M_PI, 1e-6);
}

TEST(PivotQuality, FewSamplesAndLowCoverageWarn) {
  pc::PivotSimOptions o;
  o.samples = 12;
  o.cone_deg = 12;
  o.spin_deg = 0;
  pc::PivotOptions po;
  po.method = pc::PivotMethod::kLeastSquares;  // all 12 poses used, whatever the noise
  const auto r = pc::calibratePivot(simulate(o).samples, po);
  ASSERT_TRUE(r.solved) << r.refusal;
  EXPECT_TRUE(contains(r.warnings, "only 12 poses were used; the protocol asks for at least 20"));
  EXPECT_TRUE(contains(r.warnings, "about ±45° each way"));
  // 12° of tilt gives coverage below the 15° gate.
  EXPECT_FALSE(r.passed());
  EXPECT_TRUE(contains(r.gate_failures, "rotation coverage"));
}

TEST(PivotQuality, GoodRecordingHasNoWarnings) {
  pc::PivotSimOptions o;
  o.position_noise_mm = 0.2;
  const auto r = pc::calibratePivot(simulate(o).samples);
  ASSERT_TRUE(r.passed());
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_FALSE(r.slip.slipped);
  EXPECT_EQ(r.slip.chunks, 4);
}

TEST(PivotQuality, SlipIsCaughtEvenWhenRmsLooksFine) {
  pc::PivotSimOptions o;
  o.slip_mm = 2.0;
  o.position_noise_mm = 0.2;
  const auto sim = simulate(o);
  pc::PivotOptions po;
  const auto r = pc::calibratePivot(sim.samples, po);
  ASSERT_TRUE(r.solved);
  EXPECT_LT(r.rms_error_mm, po.max_rms_mm);
  EXPECT_TRUE(r.slip.slipped);
  EXPECT_GT(r.slip.max_shift_mm, 0.5);
  EXPECT_TRUE(contains(r.warnings, "moved in the divot"));
  EXPECT_TRUE(r.passed()) << "the slip check warns by default";
  po.slip_gate = true;
  EXPECT_FALSE(pc::calibratePivot(sim.samples, po).passed());
}

TEST(PivotQuality, RmsGateIsConfigurable) {
  pc::PivotSimOptions o;
  o.position_noise_mm = 1.0;
  const auto sim = simulate(o);
  pc::PivotOptions po;
  po.method = pc::PivotMethod::kLeastSquares;
  po.max_rms_mm = 0.5;
  const auto r = pc::calibratePivot(sim.samples, po);
  ASSERT_TRUE(r.solved);
  EXPECT_FALSE(r.passed());
  po.max_rms_mm = 5.0;
  EXPECT_TRUE(pc::calibratePivot(sim.samples, po).passed());
}

}  // namespace

namespace {

TEST(PivotQuality, AdviceSaysWhichWayToTilt) {
  // Tilted ±40° forward/back (about x) but only ±6° sideways (about y): the
  // tip offset along x is poorly observed, and the advice says the pointer
  // was tilted in one plane.
  std::vector<pc::PivotSample> s;
  for (int i = 0; i < 400; ++i) {
    const double u = i / 399.0;
    const double ax = 40.0 * std::sin(2 * M_PI * 3 * u) * M_PI / 180.0;
    const double ay = 6.0 * std::cos(2 * M_PI * 5 * u) * M_PI / 180.0;
    pc::PivotSample p;
    p.rotation = (Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    p.position = Eigen::Vector3d(10, 20, -900) - p.rotation * Eigen::Vector3d(0, 0, -150);
    s.push_back(p);
  }
  const auto r = pc::calibratePivot(s);
  ASSERT_TRUE(r.solved) << r.refusal;
  EXPECT_TRUE(contains(r.warnings, "tilted mostly in one plane")) << r.warnings.size();
  EXPECT_NEAR(std::abs(r.coverage_directions.col(0).x()), 1.0, 0.05);
  EXPECT_FALSE(contains(r.warnings, "hardly pivoted"));
}

TEST(PivotQuality, HardlyPivotedGivesOneMessage) {
  pc::PivotSimOptions o;
  o.cone_deg = 12;
  o.spin_deg = 0;
  const auto r = pc::calibratePivot(simulate(o).samples);
  ASSERT_TRUE(r.solved);
  EXPECT_TRUE(contains(r.warnings, "hardly pivoted"));
  EXPECT_FALSE(contains(r.warnings, "tilted mostly in one plane"));
}

}  // namespace

namespace pivotal::cal {
namespace {

// A recorder that re-sends each pose ten times does not make the calibration
// ten times surer: repeats are left out, counted and warned about, and the
// answer and its 1σ are those of the poses once each. A pose that merely
// comes back later (not the one just before) still counts.
TEST(PivotRepeats, PosesSentAgainAreCountedOnce) {
  PivotSimOptions o;
  o.samples = 300;
  o.outlier_fraction = 0.1;
  const PivotSimulation sim = simulatePivot(o);
  const PivotResult once = calibratePivot(sim.samples);
  std::vector<PivotSample> tenfold;
  for (const PivotSample& s : sim.samples)
    for (int k = 0; k < 10; ++k) tenfold.push_back(s);
  const PivotResult again = calibratePivot(tenfold);
  ASSERT_TRUE(once.solved && again.solved);
  EXPECT_EQ(again.samples_repeated, 2700u);
  EXPECT_EQ(again.samples_invalid, once.samples_invalid);
  EXPECT_EQ(again.samples_used, once.samples_used);
  EXPECT_EQ(again.tip_offset_mm, once.tip_offset_mm);
  EXPECT_EQ(again.tip_offset_sd_mm, once.tip_offset_sd_mm);
  EXPECT_EQ(again.status[1], PoseStatus::kRepeated);
  bool warned = false;
  for (const std::string& w : again.warnings) warned = warned || w.find("2700 of 3000 poses repeat") == 0;
  EXPECT_TRUE(warned);
  // The recording played twice over: the second pass is new data in order.
  std::vector<PivotSample> twice = sim.samples;
  twice.insert(twice.end(), sim.samples.begin(), sim.samples.end());
  EXPECT_EQ(calibratePivot(twice).samples_repeated, 0u);
  // An invalid frame between two equal poses does not hide the repeat.
  std::vector<PivotSample> gap = {sim.samples[0], sim.samples[1], sim.samples[0]};
  gap[1].status = PoseStatus::kInvalid;
  EXPECT_EQ(calibratePivot(gap).status[2], PoseStatus::kRepeated);
}

}  // namespace
}  // namespace pivotal::cal
