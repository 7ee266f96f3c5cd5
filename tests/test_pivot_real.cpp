// Real recordings from real trackers (../shared/data): the published answers.
#include <gtest/gtest.h>

#include "pivot_test_util.h"
#include "pivotal/calibrate/calibration.h"
#include "test_util.h"

namespace pc = pivotal::cal;
namespace pp = pivotal::pipeline;
using pivotal::test::vectorNear;

namespace {

pp::CalibrationRun calibrateLsqr(const std::string& file, pc::PivotMethod method) {
  pp::CalibrationInput in;
  in.source.path = (pivotal::test::sharedData() / "lsqrrecipes" / file).string();
  in.source.format = pivotal::io::SourceFormat::kTable;
  in.source.columns = "x,y,z,qx,qy,qz,qw";
  pc::PivotOptions o;
  o.method = method;
  return pp::runCalibration(in, o);
}

// Published least-squares answer for pivot_clean.txt (data/README.md).
const Eigen::Vector3d kCleanTip(-17.7799, 1.1113, -156.865);
const Eigen::Vector3d kCleanPivot(146.901, -62.9689, -1042.14);

// Rounds to the number of decimals the published figure has.
double roundTo(double v, int decimals) {
  const double f = std::pow(10.0, decimals);
  return std::round(v * f) / f;
}

TEST(RealData, LsqOnCleanRecordingReproducesEveryPublishedDigit) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  const auto run = calibrateLsqr("pivot_clean.txt", pc::PivotMethod::kLeastSquares);
  const auto& r = run.result;
  ASSERT_TRUE(r.solved) << r.refusal;
  EXPECT_EQ(r.samples_total, 481u);
  EXPECT_EQ(r.samples_used, 481u);
  EXPECT_EQ(roundTo(r.tip_offset_mm.x(), 4), -17.7799);
  EXPECT_EQ(roundTo(r.tip_offset_mm.y(), 4), 1.1113);
  EXPECT_EQ(roundTo(r.tip_offset_mm.z(), 3), -156.865);
  EXPECT_EQ(roundTo(r.pivot_point_mm.x(), 3), 146.901);
  EXPECT_EQ(roundTo(r.pivot_point_mm.y(), 4), -62.9689);
  EXPECT_EQ(roundTo(r.pivot_point_mm.z(), 2), -1042.14);
  EXPECT_EQ(roundTo(r.rms_error_mm, 3), 0.511);
  EXPECT_EQ(roundTo(r.max_error_mm, 3), 1.226);
  EXPECT_TRUE(r.passed());
}

TEST(RealData, RobustOnCleanRecordingAgreesWithLsq) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_clean.txt");
  const auto run = calibrateLsqr("pivot_clean.txt", pc::PivotMethod::kRobust);
  ASSERT_TRUE(run.result.solved);
  EXPECT_TRUE(vectorNear(run.result.tip_offset_mm, kCleanTip, 0.1));
  EXPECT_TRUE(vectorNear(run.result.pivot_point_mm, kCleanPivot, 0.1));
  EXPECT_TRUE(run.result.passed());
}

TEST(RealData, RobustOnOutlierRecordingLandsNearTheCleanAnswer) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_outliers.txt");
  const auto run = calibrateLsqr("pivot_outliers.txt", pc::PivotMethod::kRobust);
  const auto& r = run.result;
  ASSERT_TRUE(r.solved) << r.refusal;
  EXPECT_EQ(r.samples_total, 480u);
  EXPECT_TRUE(vectorNear(r.tip_offset_mm, kCleanTip, 0.5));
  EXPECT_TRUE(vectorNear(r.pivot_point_mm, kCleanPivot, 0.5));
  EXPECT_GE(r.samples_rejected, 130u);
  EXPECT_LE(r.samples_rejected, 160u);
  EXPECT_TRUE(r.passed());
}

TEST(RealData, LsqOnOutlierRecordingFailsTheDefaultGate) {
  PIVOTAL_REQUIRE_SHARED("lsqrrecipes/pivot_outliers.txt");
  const auto run = calibrateLsqr("pivot_outliers.txt", pc::PivotMethod::kLeastSquares);
  ASSERT_TRUE(run.result.solved);
  EXPECT_NEAR(run.result.rms_error_mm, 33.6, 0.05);
  EXPECT_FALSE(run.result.passed());
}

TEST(RealData, PlusRecordingsCalibrateRelativeToTheReference) {
  PIVOTAL_REQUIRE_SHARED("plus/ReferenceToRASCalibration.igs.mha");
  pp::CalibrationInput in;
  in.source.path = (pivotal::test::sharedData() / "plus" / "ReferenceToRASCalibration.igs.mha").string();
  in.tool = "Stylus";
  in.reference = "Reference";
  const auto run = pp::runCalibration(in, {});
  EXPECT_EQ(run.samples.size(), 93u);
  EXPECT_EQ(run.tool_name, "Stylus");
  EXPECT_EQ(run.tool_pose_name, "StylusToReference");
  EXPECT_EQ(run.frame, "Reference");
  // This recording is a landmark-touching session, not a pivot: whatever the
  // calibration says, it must say it with finite numbers or a refusal.
  if (run.result.solved) {
    EXPECT_TRUE(run.result.tip_offset_mm.allFinite());
    EXPECT_TRUE(std::isfinite(run.result.rms_error_mm));
  } else {
    EXPECT_FALSE(run.result.refusal.empty());
  }
}

}  // namespace
