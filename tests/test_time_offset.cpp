// Estimating the time offset between the pointer's and the reference's
// streams (cal::estimateTimeOffset) against simulations with a known offset.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "cli_test_util.h"
#include "digitize_test_util.h"
#include "pivotal/cal/pivot_lsq.h"
#include "pivotal/cal/simulate.h"
#include "pivotal/cal/time_offset.h"
#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/io/plus_writer.h"
#include "test_util.h"

namespace pivotal {
namespace {

using cal::ReferencedPivotSimOptions;
using cal::TimeOffsetResult;

struct Noise {
  const char* name;
  double position_mm;
  double orientation_deg;
};
// Optical (~0.1–0.25 mm, 0.05–0.1°) and electromagnetic (~0.5–1 mm, 0.2–0.5°) trackers.
constexpr Noise kOptical{"optical", 0.2, 0.08};
constexpr Noise kEm{"EM", 0.8, 0.4};

ReferencedPivotSimOptions simOptions(double rate_hz, double offset_s, const Noise& noise, std::uint64_t seed) {
  ReferencedPivotSimOptions o;
  o.rate_hz = rate_hz;
  o.reference_time_offset_s = offset_s;
  o.position_noise_mm = noise.position_mm;
  o.orientation_noise_deg = noise.orientation_deg;
  o.seed = seed;
  return o;
}

TimeOffsetResult estimate(const ReferencedPivotSimOptions& o, const cal::TimeOffsetOptions& t = {}) {
  const cal::ReferencedPivotSimulation sim = cal::simulateReferencedPivot(o);
  return cal::estimateTimeOffset(sim.tool, sim.reference, t);
}

// Offsets −200…+200 ms, off whole frames, at 15, 30 and 60 Hz: recovered within
// a tenth of a frame with optical noise and half a frame with EM noise, and
// within 4σ of the reported uncertainty. The frame fractions are about 4σ of
// the σ measured at 60 Hz (0.45 ms optical, 2 ms EM: σ shrinks with the rate
// more slowly than the frame period, so 60 Hz is the hardest case in frames).
TEST(TimeOffset, RecoversKnownOffsetsAtTrackerRatesAndNoise) {
  const std::vector<double> all = {-0.2, -0.0731, 0.0, 0.0417, 0.1234, 0.2};
  const std::vector<double> offsets = test::testScale() < 1.0 ? std::vector<double>{-0.2, 0.0417, 0.2} : all;
  for (const Noise& noise : {kOptical, kEm})
    for (const double rate : {15.0, 30.0, 60.0})
      for (const double offset : offsets) {
        const TimeOffsetResult r = estimate(simOptions(rate, offset, noise, 7));
        SCOPED_TRACE(std::string(noise.name) + " " + std::to_string(rate) + " Hz, offset " + std::to_string(offset));
        ASSERT_TRUE(r.estimated) << r.refusal;
        const double err = r.reference_time_offset_s - offset;
        const double frames = noise.position_mm < 0.5 ? 0.1 : 0.5;
        EXPECT_LT(std::abs(err), frames / rate);
        EXPECT_LT(std::abs(err), 4.0 * r.sd_s);
        EXPECT_GT(r.sd_s, 0.0);
        EXPECT_LT(r.rms_at_estimate_mm, r.rms_at_zero_mm + 1e-9);
      }
}

// The reported σ against the spread of the errors: z = error / σ over seeds,
// offsets drawn uniformly in ±200 ms.
TEST(TimeOffset, ReportedSigmaMatchesTheScatter) {
  const int seeds = std::max(10, static_cast<int>(std::lround(100 * test::testScale())));
  for (const Noise& noise : {kOptical, kEm}) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> draw(-0.2, 0.2);
    double sum = 0.0, sum2 = 0.0;
    for (int s = 0; s < seeds; ++s) {
      const double offset = draw(rng);
      const TimeOffsetResult r = estimate(simOptions(30.0, offset, noise, 100 + static_cast<std::uint64_t>(s)));
      ASSERT_TRUE(r.estimated) << r.refusal;
      const double z = (r.reference_time_offset_s - offset) / r.sd_s;
      sum += z;
      sum2 += z * z;
    }
    const double mean = sum / seeds;
    const double sd = std::sqrt(std::max(0.0, sum2 / seeds - mean * mean));
    std::printf("[ sigma    ] %s: z over %d seeds: mean %+.3f sd %.3f\n", noise.name, seeds, mean, sd);
    // With 100 seeds the mean of a unit normal has sd 0.10 and its sd about
    // 0.07: bounds at about 4 of those, the upper one wider since over 300
    // seeds the z sd measures 1.06–1.22 (BENCHMARK.md): the σ is 10–20 % short.
    EXPECT_LT(std::abs(mean), 0.4);
    EXPECT_GT(sd, 0.7);
    EXPECT_LT(sd, 1.45);
  }
}

TEST(TimeOffset, StillReferenceIsRefused) {
  ReferencedPivotSimOptions o = simOptions(30.0, 0.05, kEm, 3);
  o.sway_deg = 0.0;
  o.sway_mm = 0.0;
  const TimeOffsetResult r = estimate(o);
  EXPECT_FALSE(r.estimated);
  EXPECT_NE(r.refusal.find("hardly moves"), std::string::npos) << r.refusal;
}

TEST(TimeOffset, NoCommonMotionIsRefused) {
  // The divot is fixed to the tracker: no offset makes the tip still in the reference's frame.
  ReferencedPivotSimOptions o = simOptions(30.0, 0.05, kOptical, 3);
  o.divot_on_reference = false;
  const TimeOffsetResult r = estimate(o);
  EXPECT_FALSE(r.estimated);
  EXPECT_NE(r.refusal.find("did not pivot in a divot fixed to the reference"), std::string::npos) << r.refusal;
}

TEST(TimeOffset, StreamsWithoutCommonTimeAreRefused) {
  cal::ReferencedPivotSimulation sim = cal::simulateReferencedPivot(simOptions(30.0, 0.0, kOptical, 3));
  for (auto& p : sim.reference) p.timestamp_s += 100.0;
  const TimeOffsetResult r = cal::estimateTimeOffset(sim.tool, sim.reference);
  EXPECT_FALSE(r.estimated);
  EXPECT_NE(r.refusal.find("share too little time"), std::string::npos) << r.refusal;
}

TEST(TimeOffset, PeriodicMotionIsRefusedAsAmbiguous) {
  // One sine of 0.6 s: shifting the reference by a period fits as well.
  ReferencedPivotSimOptions o = simOptions(30.0, 0.05, kOptical, 3);
  o.sway_period_s = 0.6;
  const TimeOffsetResult r = estimate(o);
  EXPECT_FALSE(r.estimated);
  EXPECT_NE(r.refusal.find("ambiguous"), std::string::npos) << r.refusal;
  EXPECT_NEAR(std::abs(r.second_minimum_s - 0.05), 0.6, 0.05);
}

TEST(TimeOffset, OptimumAtTheEdgeOfTheRangeIsRefused) {
  cal::TimeOffsetOptions t;
  t.range_s = 0.2;
  const TimeOffsetResult r = estimate(simOptions(30.0, 0.35, kOptical, 3), t);
  EXPECT_FALSE(r.estimated);
  EXPECT_NE(r.refusal.find("edge of the search range"), std::string::npos) << r.refusal;
  // A wider range finds it.
  t.range_s = 0.5;
  const TimeOffsetResult wide = estimate(simOptions(30.0, 0.35, kOptical, 3), t);
  ASSERT_TRUE(wide.estimated) << wide.refusal;
  EXPECT_NEAR(wide.reference_time_offset_s, 0.35, 0.1 / 30.0);
}

TEST(TimeOffset, InvalidFramesOfEitherToolAreSkipped) {
  ReferencedPivotSimOptions o = simOptions(30.0, -0.09, kOptical, 5);
  o.invalid_fraction = 0.1;
  const TimeOffsetResult r = estimate(o);
  ASSERT_TRUE(r.estimated) << r.refusal;
  EXPECT_NEAR(r.reference_time_offset_s, -0.09, 0.1 / 30.0);
  EXPECT_GT(r.samples_used, 600);  // of 901 frames, 10 % of each tool's invalid
}

TEST(TimeOffset, BadOptionsThrow) {
  cal::TimeOffsetOptions t;
  t.range_s = 0.0;
  EXPECT_THROW(cal::estimateTimeOffset({}, {}, t), std::invalid_argument);
}

// The simulation's frames (tools StylusToTracker, ReferenceToTracker).
std::vector<io::Frame> framesOf(const cal::ReferencedPivotSimulation& sim) {
  std::vector<io::Frame> frames;
  for (std::size_t i = 0; i < sim.tool.size(); ++i) {
    io::Frame f;
    f.index = static_cast<std::int64_t>(i);
    f.timestamp_s = sim.tool[i].timestamp_s;
    f.tools = {{sim.tool[i].pose, sim.tool[i].status}, {sim.reference[i].pose, sim.reference[i].status}};
    frames.push_back(f);
  }
  return frames;
}

// A two-tool PLUS recording of the simulation, as `pivotal record` writes one.
void writeRecording(const cal::ReferencedPivotSimulation& sim, const std::string& path) {
  io::writeRecordingAtomic(path, {"StylusToTracker", "ReferenceToTracker"}, [&](io::PlusSequenceWriter& w) {
    for (const io::Frame& f : framesOf(sim)) w.write(f);
  });
}

TEST(TimeOffsetCli, CalibrateEstimatesAndAppliesTheOffset) {
  test::TempDir dir;
  ReferencedPivotSimOptions o = simOptions(30.0, 0.08, kOptical, 21);
  writeRecording(cal::simulateReferencedPivot(o), dir.file("rec.igs.mha"));
  const std::string base = "calibrate " + dir.file("rec.igs.mha") + " --tool Stylus --reference Reference";

  // Without the estimate the 80 ms show in the residual.
  const test::CliRun plain = test::runPivotal(base + " -o " + dir.file("plain.json"));
  ASSERT_EQ(plain.code, 0) << plain.output;
  const auto pj = test::readJsonFile(dir.file("plain.json"));
  EXPECT_FALSE(pj.contains("time_offset"));

  const test::CliRun run = test::runPivotal(base + " --estimate-time-offset -o " + dir.file("tool.json") +
                                            " --report " + dir.file("report.json"));
  ASSERT_EQ(run.code, 0) << run.output;
  EXPECT_NE(run.output.find("time offset of the reference: 80."), std::string::npos) << run.output;
  const auto j = test::readJsonFile(dir.file("tool.json"));
  const auto& t = j.at("time_offset");
  EXPECT_TRUE(t.at("estimated").get<bool>());
  EXPECT_NEAR(t.at("reference_time_offset_s").get<double>(), 0.08, 0.1 / 30.0);
  EXPECT_GT(t.at("sd_s").get<double>(), 0.0);
  EXPECT_LT(t.at("sd_s").get<double>(), 0.002);
  EXPECT_FALSE(t.contains("cost_curve"));
  // Calibrated with the offset applied: the residual drops to the noise and
  // the tip offset is the truth.
  EXPECT_LT(j.at("rms_error_mm").get<double>(), 0.5 * pj.at("rms_error_mm").get<double>());
  const auto p = j.at("tip_offset_mm");
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.at(k).get<double>(), o.tip_offset_mm(k), 0.3);
  const auto r = test::readJsonFile(dir.file("report.json"));
  EXPECT_EQ(r.at("time_offset").at("cost_curve").size(), r.at("time_offset").at("curve_points").get<std::size_t>());

  // The estimate passed to digitize as --reference-time-offset-s pairs the same way.
  EXPECT_NE(t.at("sign").get<std::string>().find("--reference-time-offset-s"), std::string::npos);
}

TEST(TimeOffsetCli, StillReferenceIsRefusedWithExitOneAndNoToolFile) {
  test::TempDir dir;
  ReferencedPivotSimOptions o = simOptions(30.0, 0.08, kEm, 22);
  o.sway_deg = 0.0;
  o.sway_mm = 0.0;
  writeRecording(cal::simulateReferencedPivot(o), dir.file("rec.igs.mha"));
  const test::CliRun run =
      test::runPivotal("calibrate " + dir.file("rec.igs.mha") + " --tool Stylus --reference Reference" +
                       " --estimate-time-offset -o " + dir.file("tool.json") + " --report " + dir.file("report.json"));
  EXPECT_EQ(run.code, 1) << run.output;
  EXPECT_NE(run.output.find("reference hardly moves"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("tool.json")));
  const auto r = test::readJsonFile(dir.file("report.json"));
  EXPECT_FALSE(r.at("time_offset").at("estimated").get<bool>());
  EXPECT_TRUE(r.at("time_offset").at("reference_time_offset_s").is_null());
}

TEST(TimeOffsetCli, UsageErrors) {
  test::TempDir dir;
  writeRecording(cal::simulateReferencedPivot(simOptions(30.0, 0.0, kOptical, 23)), dir.file("rec.igs.mha"));
  const std::string rec = dir.file("rec.igs.mha");
  const test::CliRun no_ref =
      test::runPivotal("calibrate " + rec + " --tool Stylus --estimate-time-offset -o " + dir.file("t.json"));
  EXPECT_EQ(no_ref.code, 2) << no_ref.output;
  EXPECT_NE(no_ref.output.find("--estimate-time-offset needs --reference"), std::string::npos) << no_ref.output;
  const test::CliRun range_alone = test::runPivotal(
      "calibrate " + rec + " --tool Stylus --reference Reference --time-offset-range-s 1 -o " + dir.file("t.json"));
  EXPECT_EQ(range_alone.code, 2) << range_alone.output;
  EXPECT_NE(range_alone.output.find("needs --estimate-time-offset"), std::string::npos) << range_alone.output;
  const test::CliRun bad_range = test::runPivotal("calibrate " + rec +
                                                  " --tool Stylus --reference Reference --estimate-time-offset "
                                                  "--time-offset-range-s 0 -o " +
                                                  dir.file("t.json"));
  EXPECT_EQ(bad_range.code, 2) << bad_range.output;
  EXPECT_NE(bad_range.output.find("--time-offset-range-s"), std::string::npos) << bad_range.output;
}

// The sign matches TipStream's (digitize's --reference-time-offset-s): paired
// with +δ the tip stands still in the reference's frame; with −δ it does not.
TEST(TimeOffset, EstimateIsWhatTipStreamPairsWith) {
  const cal::ReferencedPivotSimulation sim = cal::simulateReferencedPivot(simOptions(30.0, 0.11, kOptical, 9));
  const TimeOffsetResult r = cal::estimateTimeOffset(sim.tool, sim.reference);
  ASSERT_TRUE(r.estimated) << r.refusal;
  const std::vector<io::Frame> frames = framesOf(sim);
  const auto pivotRms = [&frames](double offset_s) {
    pipeline::PairingSettings pairing;
    pairing.reference_time_offset_s = offset_s;
    pipeline::TipStream stream(std::make_unique<test::VectorSource>(frames), "Stylus", "Reference", pairing);
    std::vector<Pose> poses;
    pipeline::PairedPose p;
    while (stream.next(p))
      if (p.status == PoseStatus::kOk) poses.push_back(p.frame_from_tool);
    cal::PivotAccumulator acc;
    for (const Pose& m : poses) acc.add(m.linear(), m.translation());
    const auto fit = cal::solve(acc);
    double ssr = 0.0;
    for (const Pose& m : poses) ssr += (m * fit->tip_offset - fit->pivot_point).squaredNorm();
    return std::sqrt(ssr / static_cast<double>(poses.size()));
  };
  const double with = pivotRms(r.reference_time_offset_s);
  EXPECT_NEAR(with, r.rms_at_estimate_mm, 0.1);
  EXPECT_LT(with, 0.8);  // the noise of both tools (0.2 mm / 0.08° each) gives about 0.6 mm
  EXPECT_GT(pivotRms(-r.reference_time_offset_s), 4.0 * with);
}

// Real PLUS recordings with a reference, neither a pivot against a moving
// reference: each is refused with its reason, exit 1, no tool file.
TEST(TimeOffsetCli, RealRecordingsThatCannotTellAreRefused) {
  PIVOTAL_REQUIRE_SHARED("plus/ReferenceToRASCalibration.igs.mha");
  PIVOTAL_REQUIRE_SHARED("plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha");
  test::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"plus/ReferenceToRASCalibration.igs.mha", "did not pivot in a divot fixed to the reference"},
      {"plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha", "the reference hardly moves"}};
  for (const auto& c : cases) {
    const test::CliRun run =
        test::runPivotal("calibrate " + (test::sharedData() / c.first).string() +
                         " --tool Stylus --reference Reference --estimate-time-offset -o " + dir.file("tool.json"));
    EXPECT_EQ(run.code, 1) << run.output;
    EXPECT_NE(run.output.find(c.second), std::string::npos) << run.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("tool.json")));
  }
}

// The table of BENCHMARK.md ("Time offset"): figures measured, not asserted.
// build/tests/test_time_offset --gtest_also_run_disabled_tests --gtest_filter='*Table*'
TEST(TimeOffset, DISABLED_Table) {
  const Noise levels[] = {{"optical 0.1 mm / 0.05°", 0.1, 0.05},
                          {"optical 0.25 mm / 0.1°", 0.25, 0.1},
                          {"EM 0.5 mm / 0.2°", 0.5, 0.2},
                          {"EM 1 mm / 0.5°", 1.0, 0.5}};
  const char* count = std::getenv("PIVOTAL_TABLE_SEEDS");
  const int seeds = count != nullptr ? std::atoi(count) : 50;
  const char* first = std::getenv("PIVOTAL_TABLE_FIRST_SEED");
  const std::uint64_t seed0 = first != nullptr ? std::strtoull(first, nullptr, 10) : 100;
  std::printf(
      "| noise | rate | RMS error | max error | max error / frame | mean 1σ | z mean | z sd | refused |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (const Noise& noise : levels)
    for (const double rate : {15.0, 30.0, 60.0}) {
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> draw(-0.2, 0.2);
      double se = 0.0, maxe = 0.0, ssd = 0.0, sz = 0.0, sz2 = 0.0;
      int ok = 0;
      for (int s = 0; s < seeds; ++s) {
        const double offset = draw(rng);
        cal::TimeOffsetOptions t;
        t.linear_resampling = std::getenv("PIVOTAL_TABLE_LINEAR") != nullptr;
        const TimeOffsetResult r = estimate(simOptions(rate, offset, noise, seed0 + static_cast<std::uint64_t>(s)), t);
        if (!r.estimated) continue;
        ++ok;
        const double e = r.reference_time_offset_s - offset;
        se += e * e;
        maxe = std::max(maxe, std::abs(e));
        ssd += r.sd_s;
        sz += e / r.sd_s;
        sz2 += (e / r.sd_s) * (e / r.sd_s);
      }
      const double zm = sz / ok;
      std::printf("| %s | %.0f Hz | %.2f ms | %.2f ms | %.3f | %.2f ms | %+.2f | %.2f | %d |\n", noise.name, rate,
                  1e3 * std::sqrt(se / ok), 1e3 * maxe, maxe * rate, 1e3 * ssd / ok, zm,
                  std::sqrt(std::max(0.0, sz2 / ok - zm * zm)), seeds - ok);
    }
}

}  // namespace
}  // namespace pivotal
