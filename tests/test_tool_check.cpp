// Checking a tool before use (`pivotal check`): a short pivot recording of the
// same tool passes, a bent tool or a changed tip fails with the right
// suggestion, the Mahalanobis distance of an unchanged tool follows χ²(3),
// and the history is appended to tool.json without touching the calibration.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/calibrate/tool_check.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

using json = nlohmann::json;

const Eigen::Vector3d kTip(-12.5, 3.0, -158.0);

CalibrationRun calibrated(const Eigen::Vector3d& tip, int samples, std::uint64_t seed, double noise_mm = 0.1) {
  cal::PivotSimOptions o;
  o.samples = samples;
  o.tip_offset_mm = tip;
  o.position_noise_mm = noise_mm;
  o.seed = seed;
  CalibrationRun run;
  run.result = cal::calibratePivot(cal::simulatePivot(o).samples);
  return run;
}

io::ToolCalibration stored(const CalibrationRun& run) {
  io::ToolCalibration t;
  t.tip_offset_mm = run.result.tip_offset_mm;
  t.tip_offset_covariance_mm2 = run.result.covariance.bottomRightCorner<3, 3>();
  t.has_covariance = true;
  t.kind = "tool.json";
  return t;
}

// An unchanged tool: every check passes, D² averages 3 (its χ²(3) mean: both
// covariances are honest), and hardly any check is significant. Each trial
// draws both the stored calibration and the check: over checks of one stored
// calibration, D² carries that calibration's own error as a fixed offset.
TEST(ToolCheck, UnchangedToolPassesAndItsDistanceIsChiSquare) {
  for (const double noise : {0.1, 0.4}) {  // optical and EM tracker noise
    const int trials = test::scaled(80);
    double sum_d2 = 0.0;
    int significant = 0;
    for (int i = 0; i < trials; ++i) {
      const auto seed = static_cast<std::uint64_t>(i);
      const io::ToolCalibration tool = stored(calibrated(kTip, 600, 1000 + seed, noise));
      const ToolCheck c = checkTool(tool, calibrated(kTip, 300, 100 + seed, noise), {});
      ASSERT_EQ(c.verdict, CheckVerdict::kPassed) << "noise " << noise << " trial " << i << ": " << c.suggestion;
      sum_d2 += c.mahalanobis * c.mahalanobis;
      significant += c.significant ? 1 : 0;
    }
    // The mean of n χ²(3) draws: 3 ± 3.5 σ with σ = √(6/n).
    const double mean = sum_d2 / trials;
    std::printf("unchanged tool, noise %.1f mm: mean D^2 %.2f over %d checks (chi2(3): 3), %d significant\n", noise,
                mean, trials, significant);
    EXPECT_NEAR(mean, 3.0, 3.5 * std::sqrt(6.0 / trials)) << "noise " << noise;
    EXPECT_LE(significant, 2) << "noise " << noise;
  }
}

TEST(ToolCheck, BentToolFailsAsBentAndChangedTipAsLength) {
  const io::ToolCalibration tool = stored(calibrated(kTip, 600, 1));
  const Eigen::Vector3d axis = kTip.normalized();
  const Eigen::Vector3d across = axis.unitOrthogonal();
  const int trials = test::scaled(40);
  for (int i = 0; i < trials; ++i) {
    const std::uint64_t seed = 200 + static_cast<std::uint64_t>(i);
    const ToolCheck bent = checkTool(tool, calibrated(kTip + 1.5 * across, 300, seed), {});
    ASSERT_EQ(bent.verdict, CheckVerdict::kFailed) << i;
    EXPECT_NEAR(bent.change_across_mm, 1.5, 0.15) << i;
    EXPECT_NE(bent.suggestion.find("bent"), std::string::npos) << bent.suggestion;
    const ToolCheck longer = checkTool(tool, calibrated(kTip + 1.5 * axis, 300, seed), {});
    ASSERT_EQ(longer.verdict, CheckVerdict::kFailed) << i;
    EXPECT_NEAR(longer.change_along_mm, 1.5, 0.15) << i;
    EXPECT_NE(longer.suggestion.find("distance from the sensor"), std::string::npos) << longer.suggestion;
  }
  // 0.3 mm is significant with these uncertainties, and within the 0.5 mm gate.
  const ToolCheck small = checkTool(tool, calibrated(kTip + 0.3 * across, 600, 7), {});
  EXPECT_TRUE(small.significant);
  EXPECT_EQ(small.verdict, CheckVerdict::kPassed);
  EXPECT_NE(small.suggestion.find("within the gate"), std::string::npos) << small.suggestion;
  ToolCheckSettings strict;
  strict.gate_mm = 0.2;
  EXPECT_EQ(checkTool(tool, calibrated(kTip + 0.3 * across, 600, 7), strict).verdict, CheckVerdict::kFailed);
}

TEST(ToolCheck, WithoutAStoredCovarianceTheChecksAloneDecides) {
  io::ToolCalibration plus;  // a PLUS XML: p only
  plus.tip_offset_mm = kTip;
  plus.kind = "PLUS XML";
  const ToolCheck same = checkTool(plus, calibrated(kTip, 300, 3), {});
  EXPECT_FALSE(same.stored_covariance);
  EXPECT_EQ(same.verdict, CheckVerdict::kPassed);
  EXPECT_EQ(checkTool(plus, calibrated(kTip + Eigen::Vector3d(0, 2, 0), 300, 3), {}).verdict, CheckVerdict::kFailed);
}

TEST(ToolCheck, UnusableCheckRecordingIsInconclusive) {
  const io::ToolCalibration tool = stored(calibrated(kTip, 600, 1));
  cal::PivotSimOptions o;
  o.motion = cal::PivotMotion::kStill;
  CalibrationRun still;
  still.result = cal::calibratePivot(cal::simulatePivot(o).samples);
  const ToolCheck c = checkTool(tool, still, {});
  EXPECT_EQ(c.verdict, CheckVerdict::kInconclusive);
  EXPECT_FALSE(c.compared);
  EXPECT_NE(c.reason.find("could not be calibrated"), std::string::npos) << c.reason;
  const json entry = json::parse(checkJson(c, {}, "still.igs.mha", "abc"));
  EXPECT_EQ(entry["verdict"], "inconclusive");
  EXPECT_TRUE(entry["tip_offset_mm"].is_null());
  EXPECT_TRUE(entry["mahalanobis"].is_null());
  // The check recording's own gates: far too noisy for the RMS gate.
  const ToolCheck noisy = checkTool(tool, calibrated(kTip, 300, 4, 3.0), {});
  EXPECT_EQ(noisy.verdict, CheckVerdict::kInconclusive);
  EXPECT_NE(noisy.reason.find("own quality gates"), std::string::npos) << noisy.reason;
}

TEST(ToolCheck, SettingsAreChecked) {
  ToolCheckSettings s;
  s.gate_mm = 0.0;
  s.confidence = 1.0;
  EXPECT_EQ(s.check().size(), 2u);
}

// The CLI: calibrate, check twice, and the calibration keys stay as they were.
TEST(CheckCli, AppendsHistoryAndKeepsTheCalibration) {
  test::TempDir dir;
  const auto sim = [&](const std::string& name, const std::string& extra) {
    const test::CliRun r = test::runPivotal("simulate pivot -o " + dir.file(name) + " " + extra);
    ASSERT_EQ(r.code, 0) << r.output;
  };
  sim("cal.igs.mha", "--samples 600 --seed 5");
  sim("ok.igs.mha", "--samples 300 --seed 6");
  sim("bent.igs.mha", "--samples 300 --seed 7 --tip-offset-mm -12.5 4.5 -158.0");
  sim("still.igs.mha", "--motion still");
  const std::string tool = dir.file("tool.json");
  ASSERT_EQ(
      test::runPivotal("calibrate " + dir.file("cal.igs.mha") + " -q -o " + tool + " -o " + dir.file("s.xml")).code, 0);
  const json before = json::parse(test::readFile(tool));

  const test::CliRun ok =
      test::runPivotal("check " + tool + " " + dir.file("ok.igs.mha") + " --report " + dir.file("check.json"));
  EXPECT_EQ(ok.code, 0) << ok.output;
  EXPECT_NE(ok.output.find("PASSED"), std::string::npos) << ok.output;
  const test::CliRun bent = test::runPivotal("check " + tool + " " + dir.file("bent.igs.mha"));
  EXPECT_EQ(bent.code, 1) << bent.output;
  EXPECT_NE(bent.output.find("probably bent"), std::string::npos) << bent.output;
  const test::CliRun still = test::runPivotal("check " + tool + " " + dir.file("still.igs.mha"));
  EXPECT_EQ(still.code, 1) << still.output;
  EXPECT_NE(still.output.find("INCONCLUSIVE"), std::string::npos) << still.output;

  json after = json::parse(test::readFile(tool));
  ASSERT_TRUE(after["checks"].is_array());
  ASSERT_EQ(after["checks"].size(), 3u);
  EXPECT_EQ(after["checks"][0]["verdict"], "passed");
  EXPECT_EQ(after["checks"][1]["verdict"], "failed");
  EXPECT_EQ(after["checks"][2]["verdict"], "inconclusive");
  EXPECT_EQ(after["checks"][0]["recording_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(json::parse(test::readFile(dir.file("check.json")))["recording_sha256"],
            after["checks"][0]["recording_sha256"]);
  after.erase("checks");
  EXPECT_EQ(after, before);  // the calibration itself is untouched
  // The tool file still reads, history and all.
  const std::string digitize = "digitize " + std::string(PIVOTAL_SOURCE_DIR) +
                               "/testdata/sweep_demo.igs.mha --tool Stylus --mode sweep -q -o " + dir.file("s.pcd") +
                               " --tool-file " + tool;
  EXPECT_EQ(test::runPivotal(digitize).code, 0);

  // --no-history leaves the file as it is; a PLUS XML keeps no history.
  const std::string bytes = test::readFile(tool);
  EXPECT_EQ(test::runPivotal("check " + tool + " " + dir.file("ok.igs.mha") + " --no-history -q").code, 0);
  EXPECT_EQ(test::readFile(tool), bytes);
  const test::CliRun xml = test::runPivotal("check " + dir.file("s.xml") + " " + dir.file("ok.igs.mha"));
  EXPECT_EQ(xml.code, 0) << xml.output;
  EXPECT_NE(xml.output.find("no history: a PLUS XML keeps none"), std::string::npos) << xml.output;

  // A history that is not a list is bad input, named, and nothing is lost.
  json broken = json::parse(bytes);
  broken["checks"] = "yesterday";
  test::writeFile(dir.file("broken.json"), broken.dump(2));
  const test::CliRun b = test::runPivotal("check " + dir.file("broken.json") + " " + dir.file("ok.igs.mha"));
  EXPECT_EQ(b.code, 2) << b.output;
  EXPECT_NE(b.output.find("/checks: expected a list"), std::string::npos) << b.output;
  EXPECT_EQ(json::parse(test::readFile(dir.file("broken.json")))["checks"], "yesterday");
}

// Spin calibration from the command line: pivot then spin in one recording
// (--spin), then a spin alone completing that tool file (--method spin), and
// the refusals, each with the exit code the docs give.
TEST(SpinCli, TheTipFrameFromAPivotAndASpin) {
  test::TempDir dir;
  const auto sim = [&](const std::string& name, const std::string& extra) {
    const test::CliRun r =
        test::runPivotal("simulate pivot -o " + dir.file(name) + " --truth " + dir.file(name + ".json") +
                         " --shaft-direction 0.2 0 -1 --position-noise-mm 0.25 "
                         "--orientation-noise-deg 0.1 " +
                         extra);
    ASSERT_EQ(r.code, 0) << r.output;
  };
  sim("both.igs.mha", "--samples 400 --spin-samples 200 --seed 3");
  sim("spin.igs.mha", "--motion spin --samples 150 --seed 4");
  sim("pivot.igs.mha", "--samples 400 --seed 5");
  const json truth = json::parse(test::readFile(dir.file("both.igs.mha.json")));
  const Eigen::Vector3d shaft(truth["shaft_direction"][0].get<double>(), truth["shaft_direction"][1].get<double>(),
                              truth["shaft_direction"][2].get<double>());
  const auto axisOf = [](const json& j) {
    return Eigen::Vector3d(j["shaft"]["axis_sensor"][0].get<double>(), j["shaft"]["axis_sensor"][1].get<double>(),
                           j["shaft"]["axis_sensor"][2].get<double>());
  };
  const auto angleDeg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / 3.14159265358979323846;
  };

  // Pivot and spin in one recording.
  const std::string tool = dir.file("tool.json");
  const test::CliRun both = test::runPivotal("calibrate " + dir.file("both.igs.mha") + " --spin -o " + tool + " -o " +
                                             dir.file("stylus.xml"));
  ASSERT_EQ(both.code, 0) << both.output;
  EXPECT_NE(both.output.find("spin PASSED"), std::string::npos) << both.output;
  const json t = json::parse(test::readFile(tool));
  ASSERT_TRUE(t["shaft"]["solved"].get<bool>());
  EXPECT_EQ(t["shaft"]["segment"]["first_index"], truth["spin_first_frame"]);
  EXPECT_LT(angleDeg(axisOf(t), shaft), 4.0 * t["shaft"]["axis_sd_deg"].get<double>());
  // tip_to_tool: rotation columns X, Y, Z with Z the shaft; translation p; and the PLUS XML holds the same.
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = t["tip_to_tool"][r][c].get<double>();
  EXPECT_LT((m.block<3, 1>(0, 2) - axisOf(t)).norm(), 1e-12);
  EXPECT_LT(
      (m.block<3, 1>(0, 3) - Eigen::Vector3d(t["tip_offset_mm"][0].get<double>(), t["tip_offset_mm"][1].get<double>(),
                                             t["tip_offset_mm"][2].get<double>()))
          .norm(),
      1e-12);
  const io::ToolCalibration xml = io::readToolFile(dir.file("stylus.xml"));
  EXPECT_LT((xml.tip_offset_mm - m.block<3, 1>(0, 3)).norm(), 1e-9);
  const std::string xml_text = test::readFile(dir.file("stylus.xml"));
  EXPECT_EQ(xml_text.find("Matrix=\"1 0 0 "), std::string::npos) << "the rotation is the tip frame's: " << xml_text;
  // The digitizer reads the tool file with its shaft.
  EXPECT_NO_THROW(io::readToolFile(tool));

  // A spin alone completes a pivot-only tool file, keeping its keys.
  const std::string pivot_tool = dir.file("pivot.json");
  ASSERT_EQ(test::runPivotal("calibrate " + dir.file("pivot.igs.mha") + " -q -o " + pivot_tool).code, 0);
  const std::string spun = dir.file("spun.json");
  const test::CliRun spin = test::runPivotal("calibrate " + dir.file("spin.igs.mha") + " --method spin --tool-file " +
                                             pivot_tool + " -o " + spun + " --report " + dir.file("spin-report.json"));
  ASSERT_EQ(spin.code, 0) << spin.output;
  const json before = json::parse(test::readFile(pivot_tool));
  json after = json::parse(test::readFile(spun));
  EXPECT_LT(angleDeg(axisOf(after), shaft), 4.0 * after["shaft"]["axis_sd_deg"].get<double>());
  EXPECT_EQ(after["shaft"]["tip_offset_from"], pivot_tool);
  after.erase("shaft");
  after.erase("tip_to_tool");
  EXPECT_EQ(after, before);
  const json report = json::parse(test::readFile(dir.file("spin-report.json")));
  EXPECT_EQ(report["samples"].size(), 150u);
  EXPECT_TRUE(report["samples"][0]["tilt_deg"].is_number());

  // Refusals: a pivot recording has no spin (exit 1, the tip offset still
  // written with the shaft refused); pivoting is not a spin (exit 1, no file);
  // usage errors exit 2.
  const test::CliRun none =
      test::runPivotal("calibrate " + dir.file("pivot.igs.mha") + " --spin -o " + dir.file("n.json"));
  EXPECT_EQ(none.code, 1) << none.output;
  EXPECT_NE(none.output.find("no spin about the shaft found"), std::string::npos) << none.output;
  EXPECT_FALSE(json::parse(test::readFile(dir.file("n.json")))["shaft"]["solved"].get<bool>());
  const test::CliRun pivoting =
      test::runPivotal("calibrate " + dir.file("pivot.igs.mha") + " --method spin --tool-file " + pivot_tool + " -o " +
                       dir.file("p.json"));
  EXPECT_EQ(pivoting.code, 1) << pivoting.output;
  EXPECT_NE(pivoting.output.find("pivot, not spin"), std::string::npos) << pivoting.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("p.json")));
  EXPECT_EQ(test::runPivotal("calibrate " + dir.file("spin.igs.mha") + " --method spin -o " + dir.file("q.json")).code,
            2);
  EXPECT_EQ(test::runPivotal("calibrate " + dir.file("spin.igs.mha") + " --tool-file " + pivot_tool + " -o " +
                             dir.file("q.json"))
                .code,
            2);
  const test::CliRun from_xml =
      test::runPivotal("calibrate " + dir.file("spin.igs.mha") + " --method spin --tool-file " +
                       dir.file("stylus.xml") + " -o " + dir.file("q.json"));
  EXPECT_EQ(from_xml.code, 2) << from_xml.output;
  EXPECT_NE(from_xml.output.find("write the shaft as .xml"), std::string::npos) << from_xml.output;
  EXPECT_EQ(test::runPivotal("calibrate " + dir.file("spin.igs.mha") + " --method spin --tool-file " +
                             dir.file("stylus.xml") + " -q -o " + dir.file("q.xml"))
                .code,
            0);
}

}  // namespace
}  // namespace pivotal::pipeline
