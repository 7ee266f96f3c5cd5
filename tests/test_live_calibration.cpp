// Live calibration end to end: the test server streams a simulated pivot
// (known truth) over OpenIGTLink on 127.0.0.1; the calibration must stop by
// itself on its targets and recover the truth within its reported uncertainty.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "cli_test_util.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/calibrate/live_calibration.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

cal::PivotSimulation simulation() {
  cal::PivotSimOptions o;
  o.samples = 1500;
  o.rate_hz = 40.0;
  o.position_noise_mm = 0.1;
  o.orientation_noise_deg = 0.05;
  o.seed = 33;
  return cal::simulatePivot(o);
}

std::vector<IgtlStep> pivotScript(const cal::PivotSimulation& sim) {
  std::vector<IgtlStep> script;
  for (const cal::PivotSample& s : sim.samples) {
    IgtlStep step;
    step.device = "StylusToTracker";
    step.pose.linear() = s.rotation;
    step.pose.translation() = s.position;
    step.timestamp_s = s.timestamp_s;
    script.push_back(step);
  }
  return script;
}

TEST(LiveCalibration, CollectorAcceptsOnlyPosesThatChangedEnough) {
  pipeline::PivotCollector c(3.0, 5.0);
  cal::PivotSample s;
  EXPECT_TRUE(c.offer(s));
  EXPECT_FALSE(c.offer(s));  // the same pose again
  s.position.x() = 4.9;
  EXPECT_FALSE(c.offer(s));
  s.position.x() = 5.1;
  EXPECT_TRUE(c.offer(s));
  s.rotation = Eigen::AngleAxisd(3.1 * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(c.offer(s));
  s.status = PoseStatus::kStale;
  s.position.x() = 100.0;
  EXPECT_FALSE(c.offer(s));
  EXPECT_EQ(c.samples().size(), 3u);
}

// Pivoting only in one plane (about the sensor's x, ±40°; ±4° about y): the
// advice is to tilt the other way, the top moving along ±x.
TEST(LiveCalibration, TiltAdviceNamesTheDirectionOfLeastCoverage) {
  const Eigen::Vector3d p(0.0, 0.0, -150.0), q(10.0, 20.0, 30.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> wide(-40.0, 40.0), narrow(-4.0, 4.0);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<cal::PivotSample> samples;
  const double deg = 3.14159265358979323846 / 180.0;
  for (int i = 0; i < 60; ++i) {
    cal::PivotSample s;
    s.rotation = (Eigen::AngleAxisd(wide(rng) * deg, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(narrow(rng) * deg, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    s.position = q - s.rotation * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.index = i;
    samples.push_back(s);
  }
  cal::PivotOptions options;
  options.min_coverage_deg = 0.0;
  const cal::PivotResult fit = cal::calibratePivot(samples, options);
  ASSERT_TRUE(fit.solved) << fit.refusal;
  pipeline::LiveCalibrationSettings settings;
  const pipeline::TiltAdvice a = pipeline::tiltAdvice(fit, Eigen::Matrix3d::Identity(), "tracker", settings);
  ASSERT_TRUE(a.solved);
  EXPECT_TRUE(a.needed);
  EXPECT_LT(a.least_coverage_deg, settings.target_coverage_deg);
  EXPECT_GT(std::abs(a.least_covered_sensor.x()), 0.95);
  EXPECT_GT(std::abs(a.tilt_axis_sensor.y()), 0.95);
  EXPECT_GT(std::abs(a.top_direction.x()), 0.95);
  EXPECT_NE(a.text.find("in the tracker frame"), std::string::npos) << a.text;
  // The pointer turned by 90° about z: the same sensor direction now lies along y.
  const Eigen::Matrix3d turned = Eigen::AngleAxisd(90.0 * deg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_GT(std::abs(pipeline::tiltAdvice(fit, turned, "tracker", settings).top_direction.y()), 0.95);
  // Covered every way: no advice.
  for (int i = 0; i < 60; ++i) {
    cal::PivotSample s = samples[static_cast<std::size_t>(i)];
    s.rotation = Eigen::AngleAxisd(wide(rng) * deg, Eigen::Vector3d::UnitY()).toRotationMatrix() * s.rotation;
    s.position = q - s.rotation * p;
    samples[static_cast<std::size_t>(i)] = s;
  }
  const cal::PivotResult wide_fit = cal::calibratePivot(samples, options);
  ASSERT_TRUE(wide_fit.solved);
  settings.target_coverage_deg = 40.0;
  const pipeline::TiltAdvice none = pipeline::tiltAdvice(wide_fit, Eigen::Matrix3d::Identity(), "tracker", settings);
  EXPECT_FALSE(none.needed) << wide_fit.coverage_deg.transpose();
  EXPECT_TRUE(none.text.empty());
}

TEST(LiveCalibration, StopsOnItsTargetsAndRecoversTheTruth) {
  const cal::PivotSimulation sim = simulation();
  IgtlTestServer server(pivotScript(sim), 0, 1000);
  TempDir dir;
  pipeline::CalibrationInput in;
  in.source.path = server.address();
  in.source.idle_timeout_s = 2.0;
  in.tool = "Stylus";
  pipeline::LiveCalibrationSettings settings;
  settings.target_samples = 60;
  settings.target_coverage_deg = 50.0;
  settings.target_rms_mm = 0.5;
  settings.time_limit_s = 20.0;
  settings.record_path = dir.file("live.igs.mha");
  std::ostringstream progress;
  const auto out = pipeline::runLiveCalibration(in, cal::PivotOptions{}, settings, progress);

  EXPECT_EQ(out.stop_reason, "targets met") << progress.str();
  EXPECT_TRUE(out.targets_met);
  EXPECT_LT(out.frames_received, static_cast<std::int64_t>(sim.samples.size()));  // stopped by itself
  EXPECT_NE(progress.str().find("coverage"), std::string::npos);
  const cal::PivotResult& r = out.run.result;
  ASSERT_TRUE(r.solved);
  EXPECT_GE(r.samples_used, 60u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r.tip_offset_mm(k), sim.tip_offset_mm(k), 4.0 * r.tip_offset_sd_mm(k) + 1e-3) << k;
    EXPECT_NEAR(r.pivot_point_mm(k), sim.pivot_point_mm(k), 4.0 * r.pivot_point_sd_mm(k) + 1e-3) << k;
  }
  EXPECT_EQ(out.run.tool_pose_name, "StylusToTracker");

  // The recording holds every frame received, and reads back.
  io::SourceSpec spec;
  spec.path = settings.record_path;
  auto rec = io::openSource(spec);
  const auto frames = readAll(*rec);
  ASSERT_EQ(static_cast<std::int64_t>(frames.size()), out.frames_received);
  EXPECT_NEAR(frames.front().timestamp_s, sim.samples.front().timestamp_s, 1e-6);
}

TEST(LiveCalibration, CliWritesTheToolFileAndExitsZero) {
  const cal::PivotSimulation sim = simulation();
  IgtlTestServer server(pivotScript(sim), 0, 1000);
  TempDir dir;
  const test::CliRun run = test::runPivotal("calibrate " + server.address() +
                                            " --tool Stylus --target-samples 50 --target-coverage-deg 40"
                                            " --target-rms-mm 0.6 --time-limit 20 --idle-timeout 2 -o " +
                                            dir.file("tool.json") + " --record " + dir.file("rec.igs.mha"));
  ASSERT_EQ(run.signal, 0) << run.output;
  EXPECT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("targets met"), std::string::npos) << run.output;
  std::ifstream in(dir.file("tool.json"));
  ASSERT_TRUE(in.good()) << run.output;
  const nlohmann::json tool = nlohmann::json::parse(in);
  EXPECT_EQ(tool.at("tool_pose"), "StylusToTracker");
  EXPECT_TRUE(tool.at("passed").get<bool>());
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(tool.at("tip_offset_mm").at(k).get<double>(), sim.tip_offset_mm(k),
                4.0 * tool.at("tip_offset_sd_mm").at(k).get<double>() + 1e-3);
  EXPECT_TRUE(std::filesystem::exists(dir.file("rec.igs.mha")));
}

// A paced stream (200 Hz) with targets it cannot reach: only a signal ends it.
struct InterruptedRun {
  int code = -1;
  std::string log;
  bool tool_written = false;
  bool passed = false;
  std::int64_t recorded = 0;
};

InterruptedRun interrupt(int signal, const std::vector<std::string>& env = {}) {
  const cal::PivotSimulation sim = simulation();
  std::vector<IgtlStep> script = pivotScript(sim);
  for (std::size_t i = 0; i < script.size(); ++i) script[i].at_us = 5000 * static_cast<std::int64_t>(i);
  IgtlTestServer server(script, 0, 0);
  TempDir dir;
  const pid_t pid =
      spawnPivotal({"calibrate", server.address(), "--tool", "Stylus", "--target-samples", "100000", "--time-limit",
                    "30", "-o", dir.file("tool.json"), "--record", dir.file("rec.igs.mha")},
                   dir.file("log.txt"), env);
  InterruptedRun r;
  if (pid <= 0) return r;
  if (signal != 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
    kill(pid, signal);
  }
  r.code = waitExit(pid, 15.0);
  r.log = readFile(dir.file("log.txt"));
  r.tool_written = std::filesystem::exists(dir.file("tool.json"));
  if (r.tool_written) r.passed = nlohmann::json::parse(readFile(dir.file("tool.json"))).at("passed").get<bool>();
  io::SourceSpec spec;
  spec.path = dir.file("rec.igs.mha");
  if (std::filesystem::exists(spec.path)) {
    auto rec = io::openSource(spec);
    r.recorded = static_cast<std::int64_t>(readAll(*rec).size());
  }
  return r;
}

TEST(LiveCalibration, FirstCtrlCFinishesWithCompleteOutputs) {
  const InterruptedRun r = interrupt(SIGINT);
  ASSERT_TRUE(r.tool_written) << r.log;
  EXPECT_EQ(r.code, r.passed ? 0 : 1) << r.log;  // finished normally: the gates decide
  EXPECT_NE(r.log.find("stopped (stopped)"), std::string::npos) << r.log;
  EXPECT_GT(r.recorded, 100);  // about 2 s at 200 Hz, all of it in the recording
}

TEST(LiveCalibration, SigtermAbortsAfterWritingWhatItHas) {
  const InterruptedRun r = interrupt(SIGTERM);
  EXPECT_EQ(r.code, 143) << r.log;
  EXPECT_TRUE(r.tool_written) << r.log;
  EXPECT_GT(r.recorded, 100);
}

TEST(LiveCalibration, SecondCtrlCAbortsWith130AfterWritingWhatItHas) {
  // The test hook raises SIGINT twice once 300 frames are in (about 1.5 s).
  const InterruptedRun r = interrupt(0, {"PIVOTAL_TEST_RAISE_AFTER_FRAMES=300", "PIVOTAL_TEST_RAISE=INT,INT"});
  EXPECT_EQ(r.code, 130) << r.log;
  EXPECT_TRUE(r.tool_written) << r.log;
  EXPECT_EQ(r.recorded, 300) << r.log;
  EXPECT_NE(r.log.find("stopped (stopped)"), std::string::npos) << r.log;
}

// Issue 18, class 6: a stream whose every message fails its CRC ends the
// live calibration with an error (exit 2), leaving no recording behind.
TEST(LiveCalibration, StreamOfBadCrcsIsAnError) {
  IgtlStep bad;
  bad.kind = IgtlStep::kBadCrc;
  IgtlTestServer server(std::vector<IgtlStep>(30, bad), 0, 3000);
  TempDir dir;
  const test::CliRun r =
      test::runPivotal("calibrate " + server.address() + " --tool Stylus --connect-timeout 5 --idle-timeout 1 -o " +
                       dir.file("tool.json") + " --record " + dir.file("rec.igs.mha"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("failed its CRC check (30 of 30 messages"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("tool.json")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("rec.igs.mha.partial")));
}

TEST(LiveCalibration, LiveOptionsAreRefusedForFiles) {
  const test::CliRun run = test::runPivotal("calibrate " + std::string(PIVOTAL_SOURCE_DIR) +
                                            "/testdata/pivot_demo.igs.mha --tool Stylus --target-samples 5"
                                            " -o /nonexistent/t.json");
  EXPECT_EQ(run.code, 2) << run.output;
  EXPECT_NE(run.output.find("--target-samples applies to a live igtl:// source only"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace pivotal::test
